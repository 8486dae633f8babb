"""Compile and run time of one small TD3 program under several XLA_FLAGS sets, side by side.

The CPU test suite is dominated by XLA compiles (single-threaded). Each flag set runs in its own
fresh process (XLA reads XLA_FLAGS once, at start), the sets taking turns, ``--repeats`` times;
each process lowers and compiles a vmapped tiny Hopper TD3 program (2 seeds, 400 env steps,
16-16 networks: the tests' TINY settings) and runs it once. Printed: the median compile and run
seconds per set, their ratio to the first set, and whether every set returned the same test
returns bit for bit (the flags must not change a number the tests compare).

  JAX_PLATFORMS=cpu python -m benchmarks.compile_flags --repeats 2 --out benchmarks/results/x.json
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

BASE = "--xla_cpu_use_fusion_emitters=false --xla_cpu_parallel_codegen_split_count=1"
SETS = {
  "tests' flags before": BASE,
  "+ disable_expensive_passes": BASE + " --xla_llvm_disable_expensive_passes=true",
  "+ backend_optimization_level=0": BASE + " --xla_backend_optimization_level=0",
}

_CHILD = r"""
import json, time
import jax, jax.numpy as jnp, numpy as np
import envdesign_jax as E
from envdesign_jax import td3
from envdesign_jax.td3 import TD3Config
env = E.make("hopper")
cfg = TD3Config(total_steps=400, start_steps=200, eval_every=200, eval_episodes=2,
                hidden_sizes=(16, 16))
keys = jnp.stack([jax.random.PRNGKey(0), jax.random.PRNGKey(1)])
t0 = time.perf_counter()
compiled = jax.jit(jax.vmap(td3.make_train(cfg, env))).lower(keys).compile()
t1 = time.perf_counter()
out = jax.block_until_ready(compiled(keys))
t2 = time.perf_counter()
ret = np.asarray(out.metrics["test_return"], dtype=np.float32)
print("RESULT " + json.dumps({"compile_s": t1 - t0, "run_s": t2 - t1,
                              "test_return_hex": ret.tobytes().hex()}))
"""


def _one(flags: str) -> dict:
  env = {**os.environ, "XLA_FLAGS": flags, "JAX_PLATFORMS": os.environ.get("JAX_PLATFORMS", "cpu")}
  p = subprocess.run([sys.executable, "-c", _CHILD], env=env, capture_output=True, text=True)
  if p.returncode != 0:
    raise RuntimeError(f"XLA_FLAGS={flags!r} failed:\n{p.stderr[-2000:]}")
  line = [x for x in p.stdout.splitlines() if x.startswith("RESULT ")][-1]
  return json.loads(line[len("RESULT "):])


def main(argv=None) -> None:
  ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
  ap.add_argument("--repeats", type=int, default=2, help="processes per flag set (default 2)")
  ap.add_argument("--out", help="write the raw samples and medians to this JSON file")
  a = ap.parse_args(argv)
  if a.repeats < 1:
    ap.error(f"--repeats must be at least 1, got {a.repeats}")
  samples = {name: [] for name in SETS}
  for r in range(a.repeats):
    for name, flags in SETS.items():
      s = _one(flags)
      samples[name].append(s)
      print(f"repeat {r}: {name}: compile {s['compile_s']:.1f} s, run {s['run_s']:.2f} s",
            flush=True)
  first = next(iter(SETS))
  base_c = statistics.median(s["compile_s"] for s in samples[first])
  hexes = {s["test_return_hex"] for v in samples.values() for s in v}
  print("\n| flags | median compile (s) | vs first | median run (s) |\n|---|---|---|---|")
  medians = {}
  for name, v in samples.items():
    c = statistics.median(s["compile_s"] for s in v)
    run = statistics.median(s["run_s"] for s in v)
    medians[name] = {"compile_s": c, "run_s": run}
    print(f"| {name} | {c:.1f} | {c / base_c:.2f}x | {run:.2f} |")
  print(f"\ntest returns bit-identical across all processes: {len(hexes) == 1}")
  if a.out:
    from benchmarks.machine import machine_name
    with open(a.out, "w") as f:
      json.dump({"machine": machine_name(), "sets": SETS, "samples": samples, "medians": medians,
                 "bit_identical": len(hexes) == 1}, f, indent=1)


if __name__ == "__main__":
  main()
