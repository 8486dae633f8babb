#!/usr/bin/env python
"""Random-policy contact statistics of a port under other contact-solver options, or of the
original: how tools/build_assets/options.py ROBOT_SOLVER was chosen (issue 11; PARITY.md note G).

    PYTHONPATH=. python tools/solver_grid.py --robot halfcheetah --seed 5 --episodes 96 \
        --solver '{"iterations": 2, "dampratio": 0.85}'
    PYTHONPATH=. python tools/solver_grid.py --robot halfcheetah --seed 6 --episodes 96 --bullet

Prints one JSON line: the fraction of steps each foot (robot.foot_list) is flagged, alive per
step, the mean return and episode length, over ``--episodes`` uniform-random-action episodes of
at most ``--steps`` steps (the parity report's episodes: parity/checks/episodes.py). ``--solver``
changes the model handed to MJX before the env is built (the asset stays as it is): any of
``iterations``, ``ls_iterations`` (Newton), ``timeconst``, ``dampratio`` (every geom's contact
solref), ``solimp`` (its first three numbers), on top of the asset's own (HalfCheetah's asset
now has 2 iterations and solref 0.01 0.85: the grid's "before" row is
``{"iterations": 1, "dampratio": 1}``). An experiment, not the port's model.
"""
from __future__ import annotations

import argparse
import copy
import json
import time

import numpy as np


def patch_solver(options: dict) -> None:
  """Makes env/model.py hand MJX a model with ``options`` applied (before any env is built)."""
  from envdesign_jax.env import model as M
  unknown = sorted(set(options) - {"iterations", "ls_iterations", "timeconst", "dampratio",
                                    "solimp"})
  if unknown:
    raise SystemExit(f"--solver: unknown option(s) {unknown}; allowed: iterations, "
                     "ls_iterations, timeconst, dampratio, solimp")
  original = M.mjx_model

  def patched(mj):
    mj = copy.deepcopy(mj)
    if "iterations" in options:
      mj.opt.iterations = int(options["iterations"])
    if "ls_iterations" in options:
      mj.opt.ls_iterations = int(options["ls_iterations"])
    if "timeconst" in options:
      mj.geom_solref[:, 0] = float(options["timeconst"])
    if "dampratio" in options:
      mj.geom_solref[:, 1] = float(options["dampratio"])
    if "solimp" in options:
      mj.geom_solimp[:, :3] = np.asarray(options["solimp"], float)
    return original(mj)

  M.mjx_model = patched


def main():
  ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
  ap.add_argument("--robot", default="halfcheetah")
  ap.add_argument("--seed", type=int, default=5)
  ap.add_argument("--episodes", type=int, default=96)
  ap.add_argument("--steps", type=int, default=1000)
  ap.add_argument("--solver", default="{}", help="JSON object of solver options (the port)")
  ap.add_argument("--bullet", action="store_true", help="run the original instead of the port")
  args = ap.parse_args()
  from envdesign_jax.parity import bridge
  from envdesign_jax.parity.checks import episodes
  t0 = time.time()
  if args.bullet:
    env = bridge.load_original(args.robot, seed=args.seed)
    ep = episodes.bullet_episodes(env, args.episodes, args.seed, args.steps)
    label = "bullet"
  else:
    options = json.loads(args.solver)
    patch_solver(options)
    from envdesign_jax.parity.port import Port
    ep = episodes.port_episodes(Port(args.robot), args.episodes, args.seed, args.steps)
    label = options
  print(json.dumps({"robot": args.robot, "engine": label, "seed": args.seed,
                    "episodes": args.episodes, "flags": np.round(ep.flags, 3).tolist(),
                    "alive": round(ep.alive, 3), "return": round(float(ep.ret.mean()), 1),
                    "length": float(ep.length.mean()), "seconds": round(time.time() - t0)}))


if __name__ == "__main__":
  main()
