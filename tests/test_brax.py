"""brax's own PPO trainer runs on the env through brax's Env interface, with brax's own wrappers
(episode limit, auto-reset, vmap) and evaluator: nothing of the env is adapted for it."""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envdesign_jax as E

ppo = pytest.importorskip("brax.training.agents.ppo.train")


def _device_put_replicated(x, devices):
  """jax.device_put_replicated, removed from jax 0.10, which brax 0.14.2's PPO still calls."""
  return jax.device_put(jax.tree.map(lambda a: jnp.stack([jnp.asarray(a)] * len(devices)), x),
                        devices[0])


def test_brax_ppo_trains_on_the_env(monkeypatch):
  try:
    jax.device_put_replicated  # noqa: B018
  except AttributeError:
    monkeypatch.setattr(jax, "device_put_replicated", _device_put_replicated, raising=False)
  env = E.make("hopper")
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
