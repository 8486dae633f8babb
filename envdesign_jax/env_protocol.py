"""What the agent needs of an env: the ``Env`` protocol, met by the locomotion env and the toy
test envs alike (tests/helpers/toy_envs.py), so the agent reads attributes, not probes them.

Every method is pure and jittable; ``params`` is the env's traced pytree (``EnvParams`` for the
locomotion env), ``state`` its state pytree with at least obs, reward, terminated, truncated, t.
"""
from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import jax


@runtime_checkable
class Env(Protocol):
  """observation_size / action_size: the flat obs and action lengths; default_params: the traced
  params of the env as made; action_repeat: env steps per agent step (static); episode_length:
  the time limit in env steps (static)."""

  observation_size: int
  action_size: int
  action_repeat: int
  episode_length: int

  @property
  def default_params(self) -> Any: ...

  def reset_state(self, params, key: jax.Array) -> Any:
    """The first state of an episode."""

  def step_state(self, params, state, action: jax.Array) -> Any:
    """One agent step (``action_repeat`` env steps)."""

  def autoreset_step(self, params, state, action: jax.Array) -> tuple[Any, Any]:
    """(next state, reset where the episode ended; the true Transition of this step)."""

