"""What the run and CLI tests share: one toy env object and one small config, so that every
test of the runner (resume, checkpoints, evaluation, the CLI, cross-evaluation) hits the same
compiled program (run.get_program's cache is keyed by the env object)."""
from __future__ import annotations

import jax
import numpy as np

from envdesign_jax.td3 import TD3Config
from tests.helpers.toy_envs import make_toy

POINT_MASS = make_toy("point_mass")
# the CLI's --steps 800 --start-steps 200 --eval-every 200 --eval-episodes 2 --hidden 16,16
RUN_CFG = TD3Config(total_steps=800, start_steps=200, eval_every=200, eval_episodes=2,
                    hidden_sizes=(16, 16))
RUN_KW = dict(seeds=[0, 1], conditions=[{"action_scale": 1.0}, {"action_scale": 0.5}],
              segment_evals=1, log=None)
CLI_ARGS = ["--steps", "800", "--start-steps", "200", "--eval-every", "200",
            "--eval-episodes", "2", "--hidden", "16,16", "--jax-cache", ""]


def tree_equal(a, b) -> bool:
  la, lb = jax.tree.leaves(a), jax.tree.leaves(b)
  return len(la) == len(lb) and all(np.array_equal(np.asarray(x), np.asarray(y))
                                    for x, y in zip(la, lb, strict=True))
