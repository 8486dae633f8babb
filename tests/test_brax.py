"""The brax face: the five robots in brax's env registry, the jax shim brax's trainers need, and
brax's own PPO trainer running (and, in test_brax_learning.py, learning) on the env with brax's
own wrappers (episode limit, auto-reset, vmap) and evaluator: nothing of the env adapted for it."""
from __future__ import annotations

import jax
import numpy as np
import pytest

import envdesign_jax as E
from envdesign_jax.env import BRAX_NAMES
from envdesign_jax.env.brax import device_put_replicated

brax_envs = pytest.importorskip("brax.envs")
ppo = pytest.importorskip("brax.training.agents.ppo.train")


def test_the_five_robots_are_in_brax_registry():
  assert BRAX_NAMES == {r: f"envdesign_{r}" for r in
                        ("hopper", "walker2d", "halfcheetah", "ant", "humanoid")}
  for robot, name in BRAX_NAMES.items():
    env = brax_envs.get_environment(name)
    assert isinstance(env, E.LocomotionEnv) and isinstance(env, brax_envs.Env)
    assert env.spec.name == robot
    assert (env.observation_size, env.action_size) == (env.spec.obs_size, env.spec.action_size)
  env = brax_envs.get_environment("envdesign_walker2d", kappa=0.5, torque_scale=1.2,
                                  action_repeat=2)
  np.testing.assert_array_equal(np.asarray([env.params.kappa, env.params.torque_scale]),
                                np.float32([0.5, 1.2]))
  assert env.action_repeat == 2
  with pytest.raises(ValueError, match="kappa must be a number in \\[0, 1\\], got 2"):
    brax_envs.get_environment("envdesign_hopper", kappa=2.0)


def test_device_put_replicated_shim():
  """What jax < 0.10 returned: leaves stacked once per device, slice i on device i."""
  devices = jax.devices()
  out = device_put_replicated({"a": np.arange(3.0), "b": 2.0}, devices)
  np.testing.assert_array_equal(out["a"], np.stack([np.arange(3.0)] * len(devices)))
  assert out["b"].shape == (len(devices),) and float(out["b"][0]) == 2.0
  assert not out["b"].weak_type      # as brax strips weak types from its steps' outputs
  assert {s.device for s in out["a"].addressable_shards} == set(devices)
  with pytest.raises(ValueError, match="at least one device"):
    device_put_replicated(1.0, [])
  # importing the package gave jax the function back where jax had dropped it
  assert callable(jax.device_put_replicated)


@pytest.mark.slow
def test_brax_ppo_runs_on_the_registered_env():
  """Marked slow (brax's PPO compiles its own training and evaluation programs: 362 s of a CI
  sim on a slow 2-core machine); test_brax_learning.py, slow too, runs the trainer longer."""
  env = brax_envs.get_environment("envdesign_hopper")
  progress = []
  make_policy, params, _ = ppo.train(
      environment=env, num_timesteps=320, num_envs=4, episode_length=20, unroll_length=5,
      batch_size=4, num_minibatches=1, num_updates_per_batch=1, num_evals=2, num_eval_envs=2,
      seed=0, use_pmap_on_reset=False,
      progress_fn=lambda step, m: progress.append((step, {k: float(v) for k, v in m.items()})))
  assert [s for s, _ in progress] == [0, 320]
  for _, m in progress:
    # brax's evaluator ran whole episodes of our env: ended by a fall or by its 20-step limit
    assert 1.0 <= m["eval/avg_episode_length"] <= 20.0
    assert np.isfinite(m["eval/episode_reward"])
  # the trained policy drives the env's own brax-facing reset/step
  policy = make_policy(params, deterministic=True)
  state = env.reset(jax.random.PRNGKey(1))
  action, _ = policy(state.obs, jax.random.PRNGKey(2))
  assert action.shape == (env.action_size,)
  nxt = env.step(state, action)
  assert nxt.obs.shape == (env.observation_size,) and np.isfinite(float(nxt.reward))
