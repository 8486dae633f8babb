"""The same sweep on one device and on every device: wall time and agent steps/s side by side
(issue 6). Runs ``run.train_run`` twice in one process (compiles excluded from the rates).

    python -m benchmarks.sweep_scaling --robot hopper --seeds 32 --steps 20000 --out FILE

On a CPU, ``XLA_FLAGS=--xla_force_host_platform_device_count=4`` gives 4 virtual devices that
share the same cores: a check that the script runs, not a speed-up.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile

from benchmarks.machine import emit, machine_name


def _env(robot: str):
  """A robot name, or ``toy:<name>``: a toy env of the tests (tests/helpers/toy_envs.py, test
  code; importable when run as ``python -m benchmarks.sweep_scaling`` from the repository root)."""
  if robot.startswith("toy:"):
    from tests.helpers.toy_envs import make_toy  # only for this option: the package has no toys
    return make_toy(robot[len("toy:"):])
  return robot


def main(argv=None) -> int:
  p = argparse.ArgumentParser(description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
  p.add_argument("--robot", default="hopper", help="a robot, or toy:point_mass (a test env)")
  p.add_argument("--seeds", type=int, default=32, help="seeds of the sweep (32)")
  p.add_argument("--conditions", default="", help="conditions K=V[,K=V];K=V... (none)")
  p.add_argument("--steps", type=int, default=20_000, help="env steps per run (20000)")
  p.add_argument("--eval-every", type=int, default=5_000)
  p.add_argument("--hidden", default="256,256")
  p.add_argument("--out", default=None, help="write the markdown table here")
  a = p.parse_args(argv)

  import jax

  from envdesign_jax import run as runner
  from envdesign_jax.td3 import TD3Config
  cfg = TD3Config(total_steps=a.steps, start_steps=min(a.eval_every, a.steps),
                  eval_every=a.eval_every, eval_episodes=5,
                  hidden_sizes=tuple(int(h) for h in a.hidden.split(",")))
  conds = [{k: float(v) for k, v in (kv.split("=") for kv in c.split(","))}
           for c in a.conditions.split(";") if c] or None
  rows = []
  for devs in ([jax.devices()[0]], jax.devices()):
    logs = []
    with tempfile.TemporaryDirectory() as d:
      r = runner.train_run(_env(a.robot), cfg, list(range(a.seeds)), d, conditions=conds,
                           segment_evals=10**6, checkpoint=False, devices=devs,
                           log=logs.append)
      t = json.load(open(os.path.join(d, "timing.json")))
    rows.append(dict(devices=len(devs), split=logs[0], wall_s=t["train_s_this_call"],
                     compile_s=t["compile_s"], rate=t["agent_steps_per_s_all_runs"],
                     final=float(r.curves[r.curves.env_steps == a.steps].test_return.mean())))
    print(rows[-1], flush=True)
  base = rows[0]
  lines = [f"## Sweep scaling on {machine_name()} ({len(jax.devices())} devices)", "",
           f"`python -m benchmarks.sweep_scaling --robot {a.robot} --seeds {a.seeds} "
           f"--steps {a.steps}`"
           f"; jax {jax.__version__}; compile excluded.", "",
           "| devices | training wall (s) | agent steps/s (all runs) | speed-up | compile (s) | "
           "mean final test return |", "|---:|---:|---:|---:|---:|---:|"]
  for r in rows:
    lines.append(f"| {r['devices']} | {r['wall_s']:.1f} | {r['rate']:.0f} | "
                 f"{r['rate'] / base['rate']:.2f} | {r['compile_s']:.0f} | {r['final']:.1f} |")
  lines += ["", "Split: " + rows[-1]["split"]]
  emit(lines, a.out)
  return 0


if __name__ == "__main__":
  sys.exit(main())
