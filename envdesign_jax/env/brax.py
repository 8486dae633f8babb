"""The brax ``Env`` face of the pure env: ``reset(rng)`` / ``step(state, action)`` on
``brax.envs.base.State`` with the env's own ``params``.

``done`` is 1 at any ending and ``info['truncation']`` marks the time limit, brax's convention, so
brax's own trainers and wrappers run on it unchanged. A mixin: the class it is mixed into provides
``params``, ``reset_state``, ``step_state``, ``observation_size`` and ``action_size``.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
from brax.envs import base as brax_base


class BraxFace(brax_base.Env):
  """brax's Env interface over ``reset_state`` / ``step_state`` with ``self.params``."""

  @property
  def backend(self) -> str:
    return "mjx"

  def reset(self, rng: jax.Array) -> brax_base.State:
    s = self.reset_state(self.params, rng)
    return brax_base.State(pipeline_state=s, obs=s.obs, reward=s.reward, done=s.terminated,
                           metrics=dict(s.info), info={"truncation": s.truncated})

  def step(self, state: brax_base.State, action: jax.Array) -> brax_base.State:
    s = self.step_state(self.params, state.pipeline_state, action)
    info = dict(state.info)
    info["truncation"] = s.truncated
    return state.replace(pipeline_state=s, obs=s.obs, reward=s.reward,
                         done=jnp.maximum(s.terminated, s.truncated),
                         metrics={**state.metrics, **s.info}, info=info)
