"""Compile and run time of one TD3 program under several XLA_FLAGS sets, side by side.

The CPU test suite is dominated by XLA compiles (single-threaded). Each flag set runs in its own
fresh process (XLA reads XLA_FLAGS once, at start), the sets taking turns, ``--repeats`` times;
each process lowers and compiles a vmapped TD3 program and runs it once. By default the program is
the tests' TINY one (Hopper, 2 seeds, 400 env steps, 16-16 networks); ``--robot``, ``--seeds``,
``--steps``, ``--start-steps``, ``--eval-every`` and ``--hidden`` make it a study-sized one, whose
run time is what a long CPU training run pays. Printed: the median compile and run seconds per set
(and the run's microseconds per env step), their ratios to the first set, and whether every set
returned the same test returns bit for bit (the flags must not change a number the tests compare).

  JAX_PLATFORMS=cpu python -m benchmarks.compile_flags --repeats 2 --out benchmarks/results/x.json
  JAX_PLATFORMS=cpu python -m benchmarks.compile_flags --repeats 2 --robot walker2d --seeds 5 \
      --steps 3000 --start-steps 1000 --eval-every 3000 --hidden 256,256 --sets 0,1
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
import os
p = json.loads(os.environ["COMPILE_FLAGS_PROGRAM"])
env = E.make(p["robot"])
cfg = TD3Config(total_steps=p["steps"], start_steps=p["start_steps"], eval_every=p["eval_every"],
                eval_episodes=2, hidden_sizes=tuple(p["hidden"]))
keys = jnp.stack([jax.random.PRNGKey(i) for i in range(p["seeds"])])
t0 = time.perf_counter()
compiled = jax.jit(jax.vmap(td3.make_train(cfg, env))).lower(keys).compile()
t1 = time.perf_counter()
out = jax.block_until_ready(compiled(keys))
t2 = time.perf_counter()
ret = np.asarray(out.metrics["test_return"], dtype=np.float32)
print("RESULT " + json.dumps({"compile_s": t1 - t0, "run_s": t2 - t1,
                              "test_return_hex": ret.tobytes().hex()}))
"""


def _one(flags: str, program: dict) -> dict:
  env = {**os.environ, "XLA_FLAGS": flags, "JAX_PLATFORMS": os.environ.get("JAX_PLATFORMS", "cpu"),
         "COMPILE_FLAGS_PROGRAM": json.dumps(program)}
  p = subprocess.run([sys.executable, "-c", _CHILD], env=env, capture_output=True, text=True)
  if p.returncode != 0:
    raise RuntimeError(f"XLA_FLAGS={flags!r} failed:\n{p.stderr[-2000:]}")
  line = [x for x in p.stdout.splitlines() if x.startswith("RESULT ")][-1]
  return json.loads(line[len("RESULT "):])


def main(argv=None) -> None:
  ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
  ap.add_argument("--repeats", type=int, default=2, help="processes per flag set (default 2)")
  ap.add_argument("--out", help="write the raw samples and medians to this JSON file")
  ap.add_argument("--robot", default="hopper", help="env of the program (default hopper)")
  ap.add_argument("--seeds", type=int, default=2, help="vmapped runs (default 2)")
  ap.add_argument("--steps", type=int, default=400, help="env steps per run (default 400)")
  ap.add_argument("--start-steps", type=int, default=200,
                  help="random-action env steps before updates (default 200)")
  ap.add_argument("--eval-every", type=int, default=200,
                  help="env steps between evaluations of 2 test episodes (default 200)")
  ap.add_argument("--hidden", default="16,16", help="hidden layer sizes (default 16,16)")
  ap.add_argument("--sets", default=",".join(str(i) for i in range(len(SETS))),
                  help="indices of the flag sets to run, comma separated: " + "; ".join(
                      f"{i} {n}" for i, n in enumerate(SETS)) + " (default all)")
  a = ap.parse_args(argv)
  if a.repeats < 1:
    ap.error(f"--repeats must be at least 1, got {a.repeats}")
  from envdesign_jax.robots import ROBOTS
  if a.robot not in ROBOTS:
    ap.error(f"unknown --robot {a.robot!r}; robots: {', '.join(ROBOTS)}")
  if (a.seeds < 1 or a.steps < 1 or not 0 <= a.start_steps <= a.steps or a.eval_every < 1
      or a.steps % a.eval_every):
    ap.error(f"need --seeds >= 1, 0 <= --start-steps <= --steps and --steps a multiple of "
             f"--eval-every, got seeds {a.seeds}, steps {a.steps}, start steps "
             f"{a.start_steps}, eval every {a.eval_every}")
  try:
    hidden = [int(x) for x in a.hidden.split(",")]
    picked = [int(x) for x in a.sets.split(",")]
  except ValueError:
    ap.error(f"--hidden and --sets take comma separated integers, got {a.hidden!r}, {a.sets!r}")
  names = list(SETS)
  if not picked or any(not 0 <= i < len(names) for i in picked) or any(h < 1 for h in hidden):
    ap.error(f"--sets takes indices 0-{len(names) - 1} (got {a.sets!r}); --hidden sizes >= 1 "
             f"(got {a.hidden!r})")
  sets = {names[i]: SETS[names[i]] for i in dict.fromkeys(picked)}
  program = {"robot": a.robot, "seeds": a.seeds, "steps": a.steps, "start_steps": a.start_steps,
             "eval_every": a.eval_every, "hidden": hidden}
  samples = {name: [] for name in sets}
  for r in range(a.repeats):
    for name, flags in sets.items():
      s = _one(flags, program)
      samples[name].append(s)
      print(f"repeat {r}: {name}: compile {s['compile_s']:.1f} s, run {s['run_s']:.2f} s",
            flush=True)
  first = next(iter(sets))
  base_c = statistics.median(s["compile_s"] for s in samples[first])
  base_r = statistics.median(s["run_s"] for s in samples[first])
  hexes = {s["test_return_hex"] for v in samples.values() for s in v}
  print(f"\nprogram: {program}")
  print("\n| flags | median compile (s) | vs first | median run (s) | us per env step | vs first |"
        "\n|---|---|---|---|---|---|")
  medians = {}
  for name, v in samples.items():
    c = statistics.median(s["compile_s"] for s in v)
    run = statistics.median(s["run_s"] for s in v)
    medians[name] = {"compile_s": c, "run_s": run, "us_per_step": 1e6 * run / a.steps}
    print(f"| {name} | {c:.1f} | {c / base_c:.2f}x | {run:.2f} | {1e6 * run / a.steps:.0f} | "
          f"{run / base_r:.2f}x |")
  print(f"\ntest returns bit-identical across all processes: {len(hexes) == 1}")
  if a.out:
    from benchmarks.machine import machine_name
    with open(a.out, "w") as f:
      json.dump({"machine": machine_name(), "program": program, "sets": sets, "samples": samples,
                 "medians": medians, "bit_identical": len(hexes) == 1}, f, indent=1)


if __name__ == "__main__":
  main()
