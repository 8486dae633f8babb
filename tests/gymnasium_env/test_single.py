"""The gymnasium single env: gymnasium's own checker on all five robots, factors through
gymnasium.make, the port's own time limit counted once, and a rollout through the adapter equal
to the same rollout through the pure functions."""
from __future__ import annotations

import warnings

import jax
import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from gymnasium.utils import seeding  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

import envdesign_jax as E  # noqa: E402
from envdesign_jax.gymnasium_env import GYM_IDS, LocomotionGymEnv  # noqa: E402

ROBOTS = ["hopper", "walker2d", "halfcheetah", "ant", "humanoid"]


def test_ids_mirror_the_pybullet_names():
  assert GYM_IDS == {"hopper": "envdesign_jax/HopperBulletEnv-v0",
                     "walker2d": "envdesign_jax/Walker2DBulletEnv-v0",
                     "halfcheetah": "envdesign_jax/HalfCheetahBulletEnv-v0",
                     "ant": "envdesign_jax/AntBulletEnv-v0",
                     "humanoid": "envdesign_jax/HumanoidBulletEnv-v0"}
  for gid in GYM_IDS.values():
    spec = gymnasium.spec(gid)
    # the port truncates at its own 1000 env steps: no TimeLimit wrapper on top
    assert spec.max_episode_steps is None


@pytest.mark.parametrize("robot", ROBOTS)
def test_check_env_passes(robot):
  env = gymnasium.make(GYM_IDS[robot])
  base = env.unwrapped
  assert isinstance(base, LocomotionGymEnv) and base.robot == robot
  spec = E.get_robot(robot)
  assert base.observation_space == gymnasium.spaces.Box(-5.0, 5.0, (spec.obs_size,), np.float32)
  assert base.action_space == gymnasium.spaces.Box(-1.0, 1.0, (spec.action_size,), np.float32)
  with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    check_env(base, skip_render_check=True)
  gym_warnings = [str(w.message) for w in caught if "gymnasium" in w.filename]
  assert gym_warnings == []
  env.close()


def test_factors_pass_through_make_and_are_range_checked():
  env = gymnasium.make(GYM_IDS["hopper"], kappa=0.5, torque_scale=1.3, survival_bonus=2.0)
  p = env.unwrapped.params
  got = np.asarray([p.kappa, p.torque_scale, p.survival_bonus])
  np.testing.assert_array_equal(got, np.float32([0.5, 1.3, 2.0]))
  with pytest.raises(ValueError, match="kappa must be a number in \\[0, 1\\], got 1.5"):
    gymnasium.make(GYM_IDS["hopper"], kappa=1.5)
  with pytest.raises(ValueError, match="unknown env option"):
    gymnasium.make(GYM_IDS["hopper"], kapa=0.5)
  with pytest.raises(ValueError, match="render_mode must be None or 'rgb_array', got 'depth'"):
    LocomotionGymEnv("hopper", render_mode="depth")


def test_bad_actions_and_order_raise():
  env = LocomotionGymEnv("hopper")
  with pytest.raises(RuntimeError, match="reset"):
    env.step(np.zeros(3, np.float32))
  env.reset(seed=0)
  with pytest.raises(ValueError, match=r"hopper: action must have shape \(3,\), got \(4,\)"):
    env.step(np.zeros(4, np.float32))
  with pytest.raises(ValueError, match="reset takes no options"):
    env.reset(options={"x": 1})


def _actions(n_steps, size):
  """A fixed, varied action sequence (no randomness: the same in both rollouts)."""
  t = np.arange(n_steps)[:, None]
  j = np.arange(size)[None, :]
  return (0.8 * np.sin(0.3 * t + 1.7 * j)).astype(np.float32)


def test_rollout_equals_the_pure_functions():
  """Two episodes (reset(seed=7), then reset() without a seed) through the adapter and through
  jit(step_state) / jit(reset_state) of envdesign_jax.make with the same keys: equal bit for bit."""
  factors = {"kappa": 0.3}
  env = gymnasium.make(GYM_IDS["hopper"], **factors)
  ref = E.make("hopper", **factors)
  reset, step = jax.jit(ref.reset_state), jax.jit(ref.step_state)
  rng, _ = seeding.np_random(7)        # the generator reset(seed=7) seeds, drawn the same way
  actions = _actions(60, ref.action_size)
  ended = 0
  for episode in range(2):
    obs, info = env.reset(seed=7) if episode == 0 else env.reset()
    s = reset(ref.params, jax.random.PRNGKey(int(rng.integers(0, 2**31 - 1))))
    assert obs.dtype == np.float32 and info == {}
    np.testing.assert_array_equal(obs, np.asarray(s.obs))
    for a in actions:
      obs, rew, term, trunc, info = env.step(a)
      s = step(ref.params, s, a)
      np.testing.assert_array_equal(obs, np.asarray(s.obs))
      assert rew == float(s.reward) and isinstance(rew, float)
      assert (term, trunc) == (bool(s.terminated), bool(s.truncated))
      assert info == {k: float(v) for k, v in s.info.items()}
      if term or trunc:
        ended += 1
        break
  assert ended >= 1     # the sequence drives Hopper to a fall: the ending is compared too


def test_time_limit_is_the_ports_1000_steps():
  """HalfCheetah never falls: truncated first at env step 1000, never terminated."""
  env = gymnasium.make(GYM_IDS["halfcheetah"])
  env.reset(seed=0)
  a = np.zeros(6, np.float32)
  flags = [env.step(a)[2:4] for _ in range(1000)]
  assert all(f == (False, False) for f in flags[:-1])
  assert flags[-1] == (False, True)
