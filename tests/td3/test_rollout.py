"""Test episodes (td3.rollout.run_episodes): the early-exit while_loop (CPU default) and the
fixed-length masked scan (GPU default) give the same returns and lengths, checked against a
hand computation on a chain whose episodes end at known steps."""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from envdesign_jax.td3.rollout import run_episodes
from tests.helpers import toy_envs


@pytest.mark.parametrize("early_exit", [True, False])
def test_chain_returns_and_lengths(early_exit):
  """Reward 1.5 per step and an ending at T = 7: every episode returns 7 * 1.5 and lasts 7
  env steps, however many steps past its end the loop runs (max_steps 20)."""
  env = toy_envs.DiscountedChain(length=7, terminal_end=True)
  params = env.default_params.replace(reward=jnp.float32(1.5))
  f = jax.jit(lambda k: run_episodes(env, params, lambda o: jnp.zeros((1,)), k, 3, 20,
                                     early_exit))
  ret, length = f(jax.random.PRNGKey(0))
  np.testing.assert_allclose(np.asarray(ret), 7 * 1.5, rtol=1e-6)
  np.testing.assert_array_equal(np.asarray(length), 7)


def test_loop_and_scan_agree_on_the_point_mass():
  """Episodes cut by max_steps (the point mass never ends before its T = 50): the two forms
  give the same numbers, bit for bit."""
  env = toy_envs.PointMass()
  params = env.default_params
  policy = lambda o: -o                                        # towards the origin
  out = {e: jax.jit(lambda k, e=e: run_episodes(env, params, policy, k, 4, 30, e))(
      jax.random.PRNGKey(1)) for e in (True, False)}
  for a, b in zip(out[True], out[False], strict=True):
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
  np.testing.assert_array_equal(np.asarray(out[True][1]), 30)
