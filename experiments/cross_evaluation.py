"""Train on some values of one traced factor, test every trained policy on a grid of values.

The study's generalisation tests: a policy trained at kappa = 0 tested on broader kappas against
policies trained and tested on the same kappa (section "initial-state distribution"); trained with
a survival bonus, tested without; trained at one torque limit, tested at others.

    python experiments/cross_evaluation.py --robot hopper --factor kappa \\
        --train 0,0.5,1 --test 0,0.2,0.4,0.6,0.8,1 --seeds 10 --full
    python experiments/cross_evaluation.py              # a small CPU run of the above (minutes)

The run size is a preset of envdesign_jax.td3.PRESETS (``small`` unless ``--full``; ``--steps``
and ``--seeds`` override it).

All training values x seeds train in ONE jitted program (the factor is traced); the trained
policies are then evaluated, again in one program per test value. Writes under --out:
the run folder (curves.csv, curves.png, run_info.json, checkpoints), cross_eval.csv (one row per
train value, seed and test value) and cross_eval.md (mean +- std over seeds: train values x test
values), each headed by the command, commit and device that made it.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys

import jax
import numpy as np
import pandas as pd

from envdesign_jax import factors
from envdesign_jax import run as run_lib
from envdesign_jax.run import run_info
from envdesign_jax.run.programs import env_label
from envdesign_jax.td3 import PRESETS


def _floats(text, option):
  try:
    return [float(x) for x in text.split(",") if x.strip()]
  except ValueError:
    raise SystemExit(f"error: {option} takes comma-separated numbers, got {text!r}") from None


def check_values(factor, train_values, test_values):
  """Refuses, before any training, an empty --train / --test and values outside the factor's
  range (for the robots' env factors)."""
  for option, values in (("--train", train_values), ("--test", test_values)):
    if not values:
      raise ValueError(f"{option} needs at least one value of {factor}, got none")
    if factor in factors.PARAM_RANGES:
      try:
        factors.check_values({factor: list(values)})
      except ValueError as e:
        raise ValueError(f"{option}: {e}") from None


def _commit() -> str:
  """The code's commit (run_info.source_state), marked when its checkout had changes."""
  git = run_info.source_state()
  if git["commit"] is None:
    return "? (not a git checkout)"
  return git["commit"][:9] + (" with uncommitted changes" if git["dirty"] else "")


def run(robot, factor, train_values, test_values, seeds, config, out, n_episodes=10,
        env_kwargs=None, log=print):
  """Trains every train value x seed in one program, then tests on every test value.
  ``robot``: a robot name or an Env object. Returns (DataFrame of every test, markdown table)."""
  check_values(factor, train_values, test_values)
  conditions = [{factor: v} for v in train_values]
  run_lib.train_run(robot, config, seeds=seeds, run_dir=out, env_kwargs=env_kwargs,
                    conditions=conditions, log=log)
  env = None if isinstance(robot, str) else robot
  frames = [run_lib.evaluate_run(out, n_episodes=n_episodes, env=env, **{factor: v})
            .assign(test_value=v) for v in test_values]
  df = pd.concat(frames, ignore_index=True).rename(columns={factor: "test_" + factor})
  df["train_value"] = [float(c.split("=")[1]) if "=" in str(c) else np.nan for c in df.condition]
  table = df.groupby(["train_value", "test_value"]).test_return.agg(["mean", "std"]).reset_index()
  head = "| trained at " + factor + " \\ tested at | " + " | ".join(f"{v:g}" for v in test_values)
  lines = [head + " |", "|---|" + "---|" * len(test_values)]
  for tv in train_values:
    cells = []
    for v in test_values:
      r = table[(table.train_value == tv) & (table.test_value == v)]
      cells.append(f"{r['mean'].iloc[0]:.1f} ± {r['std'].iloc[0]:.1f}" if len(r) else "")
    lines.append(f"| {tv:g} | " + " | ".join(cells) + " |")
  dev = jax.devices()[0]
  stamp = (f"Made by `{' '.join(sys.argv)}` at commit {_commit()} on {dev.platform} "
           f"({dev.device_kind}); robot {env_label(robot)}, seeds {list(seeds)}, "
           f"{config.total_steps} env steps, {n_episodes} test episodes per policy and value.")
  md = f"# Cross-evaluation over {factor}\n\n{stamp}\n\nTest return, mean ± std over seeds.\n\n" + \
       "\n".join(lines) + "\n"
  df.to_csv(os.path.join(out, "cross_eval.csv"), index=False)
  with open(os.path.join(out, "cross_eval.md"), "w") as f:
    f.write(md)
  return df, md


def main(argv=None):
  ap = argparse.ArgumentParser(description=__doc__,
                               formatter_class=argparse.RawDescriptionHelpFormatter)
  ap.add_argument("--robot", default="hopper")
  ap.add_argument("--factor", default="kappa", help="a traced env factor (EnvParams field)")
  ap.add_argument("--train", default="0,1", help="comma-separated training values")
  ap.add_argument("--test", default="0,0.5,1", help="comma-separated test values")
  ap.add_argument("--seeds", type=int, default=None, help="seeds (default: the preset's)")
  ap.add_argument("--episodes", type=int, default=5, help="test episodes per policy and value")
  ap.add_argument("--full", action="store_true", help="the study's settings (GPU)")
  ap.add_argument("--steps", type=int, default=None, help="env steps (default: the preset's)")
  ap.add_argument("--out", default=None)
  args = ap.parse_args(argv)
  preset = PRESETS["full" if args.full else "small"]
  config = preset.config
  if args.steps:
    config = dataclasses.replace(config, total_steps=args.steps)
  out = args.out or os.path.join("results", f"cross_eval_{args.robot}_{args.factor}")
  train, test = _floats(args.train, "--train"), _floats(args.test, "--test")
  try:
    check_values(args.factor, train, test)
  except ValueError as e:
    ap.error(str(e))
  _, md = run(args.robot, args.factor, train, test, list(range(args.seeds or preset.seeds)),
              config, out, n_episodes=args.episodes)
  print(md)
  return 0


if __name__ == "__main__":
  sys.exit(main())
