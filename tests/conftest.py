import os
import subprocess
import sys

os.environ.setdefault("JAX_PLATFORMS", "cpu")
# XLA's CPU fusion emitters double MJX compile times here (measured: mjx.step of Hopper 17.5 s ->
# 8.1 s on 2 cores) for the same run time; the tests are dominated by compilation. Set only where
# the installed XLA knows the flags (jaxlib 0.11.2, which pip takes on Python 3.12, aborts on an
# unknown --xla_cpu_use_fusion_emitters): one probe in a subprocess, before jax is imported here.
# --xla_llvm_disable_expensive_passes: LLVM's costly optimisation passes off; the tests' tiny
# Hopper TD3 program compiles in 0.85x the time (medians 297 s vs 348 s, side by side on an idle
# CPU) with bit-identical returns (benchmarks/RESULTS.md, benchmarks/compile_flags.py).
_FAST_FLAGS = ("--xla_cpu_use_fusion_emitters=false --xla_cpu_parallel_codegen_split_count=1"
               " --xla_llvm_disable_expensive_passes=true")
if "XLA_FLAGS" not in os.environ:
  _probe = subprocess.run(
    [sys.executable, "-c", "import jax.numpy as j; j.zeros(1).block_until_ready()"],
    env={**os.environ, "XLA_FLAGS": _FAST_FLAGS}, capture_output=True)
  if _probe.returncode == 0:
    os.environ["XLA_FLAGS"] = _FAST_FLAGS


# The files whose tests take minutes, longest first (estimated from the 30 slowest tests that
# two CI sims of 2026-12-20 printed, summed per file). `make test` runs two workers that take
# whole files in this order (pytest-xdist: -n 2 --dist loadfile --no-loadscope-reorder), so the
# long files start first and the two workers end together instead of one finishing a long file
# alone.
LONG_FILES_FIRST = (
  "tests/study/test_sections_run.py",
  "tests/td3/test_traced_repeat.py",       # about 6 minutes: three Hopper programs compile
  "tests/env/test_locomotion.py",
  "tests/test_notebook.py",
  "tests/parity/test_checks.py",
  "tests/cli/test_train.py",
  "tests/run/test_sharding.py",
  "tests/gymnasium_env/test_vector.py",
  "tests/env/test_fuzz.py",
)


def pytest_collection_modifyitems(config, items):
  rank = {path: i for i, path in enumerate(LONG_FILES_FIRST)}
  # a stable sort: the other files, and the tests within a file, keep their order
  items.sort(key=lambda item: rank.get(item.nodeid.split("::")[0], len(rank)))
