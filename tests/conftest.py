import os
import subprocess
import sys

os.environ.setdefault("JAX_PLATFORMS", "cpu")
# XLA's CPU fusion emitters double MJX compile times here (measured: mjx.step of Hopper 17.5 s ->
# 8.1 s on 2 cores) for the same run time; the tests are dominated by compilation. Set only where
# the installed XLA knows the flags (jaxlib 0.11.2, which pip takes on Python 3.12, aborts on an
# unknown --xla_cpu_use_fusion_emitters): one probe in a subprocess, before jax is imported here.
# --xla_llvm_disable_expensive_passes: LLVM's costly optimisation passes off, about halves the
# compile of a tiny Hopper TD3 program with bit-identical results (benchmarks/RESULTS.md).
_FAST_FLAGS = ("--xla_cpu_use_fusion_emitters=false --xla_cpu_parallel_codegen_split_count=1"
               " --xla_llvm_disable_expensive_passes=true")
if "XLA_FLAGS" not in os.environ:
  _probe = subprocess.run(
    [sys.executable, "-c", "import jax.numpy as j; j.zeros(1).block_until_ready()"],
    env={**os.environ, "XLA_FLAGS": _FAST_FLAGS}, capture_output=True)
  if _probe.returncode == 0:
    os.environ["XLA_FLAGS"] = _FAST_FLAGS
