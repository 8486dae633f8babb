"""TD3 learns on the MJX Hopper with the CPU main job's settings."""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envdesign_jax as E
from envdesign_jax import td3
from envdesign_jax.td3 import TD3Config


@pytest.mark.slow
def test_hopper_learns():
  """The CPU main job's settings on the MJX Hopper (2 seeds, 20k env steps, 64-64 networks)
  beat the random start. Once about 2.5 min on a 2-core CPU; 512-543 s in the CI sims of
  2026-12-20, so marked slow for CI's 90 minutes. TD3's learning check in CI is
  tests/td3/test_program.py's point mass."""
  env = E.make("hopper")
  cfg = TD3Config(total_steps=20_000, start_steps=2_000, eval_every=2_000, eval_episodes=5,
                  hidden_sizes=(64, 64))
  train = td3.make_train(cfg, env)
  keys = jnp.stack([jax.random.PRNGKey(0), jax.random.PRNGKey(1)])
  out = jax.jit(jax.vmap(train))(keys)
  ret = np.asarray(out.metrics["test_return"])
  assert ret[:, -3:].mean() > ret[:, :2].mean() + 50.0, ret
