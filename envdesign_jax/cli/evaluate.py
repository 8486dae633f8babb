"""Test a trained run's final policies on another condition, e.g. the study's generalisation
test (trained on kappa = 0, tested on broader kappas)::

    python -m envdesign_jax.evaluate runs/hopper --kappa 0.5 --episodes 10
"""
from __future__ import annotations

import argparse
import dataclasses
import sys

from envdesign_jax.factors import EnvParams
from envdesign_jax.run import evaluate_run


def build_parser() -> argparse.ArgumentParser:
  p = argparse.ArgumentParser(
      prog="python -m envdesign_jax.evaluate",
      description="Test a trained run's final policies (one per seed and condition; its "
                  "exported policy/, else its latest checkpoint) on a given condition: "
                  "deterministic episodes, mean return and length per seed.")
  p.add_argument("run_dir", help="a run folder written by python -m envdesign_jax.train")
  p.add_argument("--episodes", type=int, default=10, help="test episodes per seed (10)")
  p.add_argument("--seed", type=int, default=12345,
                 help="key of the test starts, folded with each training seed: every seed's "
                      "policies start from their own draw (12345)")
  p.add_argument("--out", default=None, help="write the table as CSV here")
  p.add_argument("--per-episode", action="store_true",
                 help="one row per test episode (return, length) instead of per seed")
  for f in dataclasses.fields(EnvParams):
    p.add_argument("--" + f.name.replace("_", "-"), type=float, default=None,
                   help=f"test value of the traced env factor {f.name} (default: the run's "
                        "eval value)")
  return p


def main(argv=None) -> int:
  a = build_parser().parse_args(argv)
  overrides = {f.name: getattr(a, f.name) for f in dataclasses.fields(EnvParams)
               if getattr(a, f.name) is not None}
  try:
    df = evaluate_run(a.run_dir, n_episodes=a.episodes, seed=a.seed,
                      per_episode=a.per_episode, **overrides)
  except ValueError as e:                # a bad factor, not a run folder: one line, as train's
    print(f"error: {e}", file=sys.stderr)
    return 2
  print(df.to_string(index=False))
  if a.out:
    df.to_csv(a.out, index=False)
  return 0


if __name__ == "__main__":
  sys.exit(main())
