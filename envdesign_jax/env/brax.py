"""The brax ``Env`` face of the pure env: ``reset(rng)`` / ``step(state, action)`` on
``brax.envs.base.State`` with the env's own ``params``.

``done`` is 1 at any ending and ``info['truncation']`` marks the time limit, brax's convention, so
brax's own trainers and wrappers run on it unchanged. A mixin: the class it is mixed into provides
``params``, ``reset_state``, ``step_state``, ``observation_size`` and ``action_size``.

brax 0.14.2's trainers (PPO, SAC, APG and ``brax.training.pmap``) call
``jax.device_put_replicated``, which jax 0.10 removed; importing this module puts back an
equivalent where jax lacks it (``ensure_brax_compat``), so brax's trainers run on the installed jax.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
from brax.envs import base as brax_base


def device_put_replicated(x, devices):
  """What ``jax.device_put_replicated(x, devices)`` returned: every leaf of ``x`` stacked
  ``len(devices)`` times on a new leading axis, slice i on ``devices[i]``, laid out as ``jax.pmap``
  lays out its outputs and without weak types, as brax strips them from its pmapped steps' outputs
  (so the state brax replicates and the states its steps return have one sharding and one type, and
  its jitted evaluator and training epoch are not compiled twice)."""
  devices = list(devices)
  if not devices:
    raise ValueError("device_put_replicated: devices must name at least one device, got []")
  def stack(a):
    a = jnp.asarray(a)
    return jnp.stack([jnp.asarray(a, dtype=a.dtype)] * len(devices))

  stacked = jax.tree.map(stack, x)
  return jax.pmap(lambda t: t, devices=devices)(stacked)


def ensure_brax_compat() -> None:
  """Gives jax back ``device_put_replicated`` (removed in jax 0.10, still called by brax 0.14.2's
  trainers) when it is missing; a jax that has it is left alone."""
  if not hasattr(jax, "device_put_replicated"):
    jax.device_put_replicated = device_put_replicated


ensure_brax_compat()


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
