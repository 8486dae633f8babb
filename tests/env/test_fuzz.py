"""Fuzz: every robot stepped with random, huge (1e20, 3e38) and non-finite (nan, +-inf) actions,
64 vmapped envs x 160 steps = 1e4 steps per robot (one compiled program per robot), without
resets, so ended states are stepped on too: every state, observation and reward stays finite
(issue 12)."""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envdesign_jax as E
from envdesign_jax import factors

N_ENVS, N_STEPS = 64, 160
# Hopper (one of the robots that failed before the fix) in CI; the others compile for minutes on
# CI's two cores, so they are marked slow: `pytest -m slow tests/env/test_fuzz.py` runs them.
ROBOTS = ("hopper",) + tuple(pytest.param(r, marks=pytest.mark.slow)
                             for r in ("walker2d", "halfcheetah", "ant", "humanoid"))


def _actions(key, n_act):
  """[N_STEPS, N_ENVS, n_act]: per (step, env) one kind: uniform [-1, 1], +-1, x 1e20, x 3e38,
  or uniform with some entries nan / +inf / -inf."""
  k1, k2, k3, k4 = jax.random.split(key, 4)
  shape = (N_STEPS, N_ENVS, n_act)
  u = jax.random.uniform(k1, shape, minval=-1.0, maxval=1.0)
  kind = jax.random.randint(k2, (N_STEPS, N_ENVS, 1), 0, 6)
  special = jnp.array([jnp.nan, jnp.inf, -jnp.inf])[jax.random.randint(k3, shape, 0, 3)]
  holes = jax.random.uniform(k4, shape) < 0.3
  return jnp.select([kind == 0, kind == 1, kind == 2, kind == 3, kind == 4],
                    [u, jnp.sign(u), u * 1e20, u * 3e38, jnp.where(holes, special, u)],
                    jnp.where(holes, special, u * 1e20))


def _finite(tree):
  leaves = [x for x in jax.tree.leaves(tree) if jnp.issubdtype(x.dtype, jnp.floating)]
  return jnp.all(jnp.stack([jnp.all(jnp.isfinite(x)) for x in leaves]))


@pytest.mark.parametrize("robot", ROBOTS)
def test_every_state_observation_and_reward_stays_finite(robot):
  env = E.make(robot)
  params = factors.batch_params(env, N_ENVS)

  @jax.jit
  def fuzz(key):
    k_reset, k_act = jax.random.split(key)
    s = jax.vmap(env.reset_state)(params, jax.random.split(k_reset, N_ENVS))

    def body(s, a):
      s = jax.vmap(env.step_state)(params, s, a)
      ok = (_finite(s.data.qpos) & _finite(s.data.qvel) & _finite(s.obs) & _finite(s.reward)
            & _finite(s.info) & _finite(s.data))
      return s, (ok, s.terminated > 0, s.info["nonfinite_action"] > 0)

    _, (ok, ended, nonfinite) = jax.lax.scan(body, s, _actions(k_act, env.action_size))
    return ok, ended, nonfinite

  ok, ended, nonfinite = jax.device_get(fuzz(jax.random.PRNGKey(0)))
  bad = np.flatnonzero(~ok)
  assert ok.all(), f"{robot}: non-finite state, observation or reward at steps {bad[:10]}"
  assert nonfinite.any() and ended[-1].all()    # the fuzz reached the non-finite paths
