"""The gymnasium vector env: same-step autoreset with the final observation kept, checked step by
step against the pure functions (vmapped step_state, and reset_state where an episode ended)."""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from gymnasium.utils import seeding  # noqa: E402
from gymnasium.vector import AutoresetMode  # noqa: E402

import envdesign_jax as E  # noqa: E402
from envdesign_jax.gymnasium_env import GYM_IDS, LocomotionVectorEnv  # noqa: E402

N = 4
FACTORS = {"episode_length": 30, "kappa": 0.2}   # a short limit: both endings within the test


def _actions(n_steps):
  """Per env a fixed pattern: still, full torque, opposite torque, a sine (Hopper: 3 joints)."""
  t = np.arange(n_steps)[:, None]
  sine = 0.8 * np.sin(0.3 * t + 1.7 * np.arange(3)[None, :])
  a = np.stack([np.zeros_like(sine), np.ones_like(sine), -np.ones_like(sine), sine], axis=1)
  return a.astype(np.float32)                   # [steps, N, 3]


def test_make_vec_gives_the_jitted_vector_env():
  envs = gymnasium.make_vec(GYM_IDS["hopper"], num_envs=N, **FACTORS)
  assert isinstance(envs, LocomotionVectorEnv)
  assert envs.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
  assert envs.single_observation_space == gymnasium.spaces.Box(-5, 5, (15,), np.float32)
  assert envs.observation_space.shape == (N, 15) and envs.action_space.shape == (N, 3)
  assert envs.action_space.dtype == np.float32
  with pytest.raises(RuntimeError, match="reset"):
    envs.step(np.zeros((N, 3), np.float32))
  obs, infos = envs.reset(seed=3)
  assert obs.shape == (N, 15) and obs.dtype == np.float32 and infos == {}
  assert envs.observation_space.contains(obs)
  with pytest.raises(ValueError, match=r"hopper: action must have shape \(4, 3\), got \(3,\)"):
    envs.step(np.zeros(3, np.float32))
  with pytest.raises(ValueError, match="num_envs must be an int >= 1, got 0"):
    LocomotionVectorEnv("hopper", num_envs=0)
  with pytest.raises(ValueError, match="kappa must be a number in \\[0, 1\\]"):
    gymnasium.make_vec(GYM_IDS["hopper"], num_envs=2, kappa=-0.1)


def test_autoreset_and_final_obs_match_the_pure_functions():
  envs = gymnasium.make_vec(GYM_IDS["hopper"], num_envs=N, **FACTORS)
  ref = E.make("hopper", **FACTORS)
  reset = jax.jit(jax.vmap(ref.reset_state, in_axes=(None, 0)))
  step = jax.jit(jax.vmap(ref.step_state, in_axes=(None, 0, 0)))
  rng, _ = seeding.np_random(11)       # the generator reset(seed=11) seeds, drawn the same way
  keys = jax.random.split(jax.random.PRNGKey(int(rng.integers(0, 2**31 - 1))), N)
  s = reset(ref.params, keys)
  obs, _ = envs.reset(seed=11)
  np.testing.assert_array_equal(obs, np.asarray(s.obs))
  seen_term = seen_trunc = 0
  for a in _actions(75):
    obs, rew, term, trunc, infos = envs.step(a)
    nxt = step(ref.params, s, jnp.asarray(a))
    done = np.asarray((nxt.terminated + nxt.truncated) > 0)
    np.testing.assert_array_equal(rew, np.asarray(nxt.reward))
    np.testing.assert_array_equal(term, np.asarray(nxt.terminated) > 0)
    np.testing.assert_array_equal(trunc, np.asarray(nxt.truncated) > 0)
    # where an episode ended, the returned obs is a fresh episode's (reset from its own key)
    fresh = reset(ref.params, nxt.key)
    s = jax.tree.map(lambda f, x: jnp.where(done.reshape((-1,) + (1,) * (x.ndim - 1)), f, x),
                     fresh, nxt)
    np.testing.assert_array_equal(obs, np.asarray(s.obs))
    for k, v in nxt.info.items():
      np.testing.assert_array_equal(infos[f"_{k}"], ~done)
      np.testing.assert_array_equal(infos[k][~done], np.asarray(v)[~done])
    if done.any():
      np.testing.assert_array_equal(infos["_final_obs"], done)
      np.testing.assert_array_equal(infos["_final_info"], done)
      for i in range(N):
        if done[i]:
          np.testing.assert_array_equal(infos["final_obs"][i], np.asarray(nxt.obs[i]))
          assert not np.array_equal(infos["final_obs"][i], obs[i])
        else:
          assert infos["final_obs"][i] is None
      for k, v in nxt.info.items():
        np.testing.assert_array_equal(infos["final_info"][k][done], np.asarray(v)[done])
    else:
      assert "final_obs" not in infos and "final_info" not in infos
    seen_term += int(term.sum())
    seen_trunc += int(trunc.sum())
  # the still env reaches the 30-step limit, the torqued ones fall: both endings were compared
  assert seen_term >= 1 and seen_trunc >= 1
