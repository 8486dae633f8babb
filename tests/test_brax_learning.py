"""brax's own PPO learns on the registered Hopper: the deterministic policy's evaluation return
and episode length, as brax's evaluator reports them through ``progress_fn``, rise from the
initial policy's to the trained one's over 40960 env steps.

Measured on the 2-core CPU (brax 0.14.2, jax 0.10.2; a run is deterministic on one CPU), at
steps 0 / 20480 / 40960, return and episode length: seed 0 (this test) 40.1 / 60.7 / 90.5 and
27.3 / 64.2 / 60.8; seed 1 41.0 / 75.3 / 89.8 and 30.8 / 49.2 / 60.8; seed 2 41.7 / 39.3 / 73.6
and 32.0 / 42.0 / 49.5. The margins below (return x1.5, length x1.3) hold on all three seeds and
fail an env whose reward or observation does not follow the physics.
Slow: four compilations of brax's programs (evaluator and training epoch, each twice) take
minutes on the 2-core CPU; test_brax.py keeps the cheap interface check in CI.
"""
from __future__ import annotations

import pytest

pytest.importorskip("brax.training.agents.ppo.train")

from brax import envs as brax_envs  # noqa: E402
from brax.training.agents.ppo import train as ppo  # noqa: E402

import envdesign_jax  # noqa: E402,F401  (registers envdesign_hopper ...)


@pytest.mark.slow
def test_brax_ppo_improves_the_hopper_return():
  env = brax_envs.get_environment("envdesign_hopper")
  progress = []
  ppo.train(
      environment=env, num_timesteps=40_960, num_envs=32, episode_length=200, unroll_length=10,
      batch_size=32, num_minibatches=4, num_updates_per_batch=4, learning_rate=3e-4,
      entropy_cost=1e-3, discounting=0.97, normalize_observations=True, num_evals=3,
      num_eval_envs=16, deterministic_eval=True, seed=0, use_pmap_on_reset=False,
      progress_fn=lambda step, m: progress.append(
          (step, float(m["eval/episode_reward"]), float(m["eval/avg_episode_length"]))))
  assert [s for s, _, _ in progress] == [0, 20_480, 40_960]
  (_, ret0, len0), (_, ret1, len1) = progress[0], progress[-1]
  assert ret1 > 1.5 * ret0, progress
  assert len1 > 1.3 * len0, progress
