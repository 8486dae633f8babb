"""A replay buffer in JAX: fixed-capacity circular arrays, insert one transition, sample a batch.

Pure functions over a ``Buffer`` pytree, so the buffer lives inside the jitted training scan and
``vmap`` gives every seed its own buffer. The study's buffer holds the whole run (capacity =
agent steps of the run); a smaller capacity wraps around and overwrites the oldest transitions.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct


@struct.dataclass
class Buffer:
  """Circular storage of transitions.

  obs, next_obs [capacity, obs_size]; action [capacity, action_size]; reward, terminated,
  truncated [capacity] (float32; terminated = natural ending, truncated = time limit, kept apart
  so the bootstrap rule is chosen by the loss, not baked in); ptr [] the next slot to write;
  size [] how many slots hold data (<= capacity).
  """

  obs: jax.Array
  action: jax.Array
  reward: jax.Array
  next_obs: jax.Array
  terminated: jax.Array
  truncated: jax.Array
  ptr: jax.Array
  size: jax.Array

  @property
  def capacity(self) -> int:
    return self.reward.shape[-1]


@struct.dataclass
class Batch:
  """A sampled batch: obs [B, obs], action [B, act], reward/terminated/truncated [B], next_obs."""

  obs: jax.Array
  action: jax.Array
  reward: jax.Array
  next_obs: jax.Array
  terminated: jax.Array
  truncated: jax.Array


def init(capacity: int, obs_size: int, action_size: int) -> Buffer:
  """An empty buffer of ``capacity`` transitions (float32 storage)."""
  if not isinstance(capacity, int) or capacity < 1:
    raise ValueError(f"buffer capacity must be an int >= 1, got {capacity!r}")
  z = lambda *shape: jnp.zeros(shape, jnp.float32)
  return Buffer(obs=z(capacity, obs_size), action=z(capacity, action_size), reward=z(capacity),
                next_obs=z(capacity, obs_size), terminated=z(capacity), truncated=z(capacity),
                ptr=jnp.zeros((), jnp.int32), size=jnp.zeros((), jnp.int32))


def add(buf: Buffer, obs, action, reward, next_obs, terminated, truncated,
        mask=None) -> Buffer:
  """Writes one transition at ``ptr`` (overwriting the oldest once full); returns the buffer.
  ``mask`` (a bool scalar, traced): write only where it is true, else leave the buffer as it
  was (a select, no branch)."""
  i = buf.ptr
  cap = buf.capacity

  def put(arr, x):
    x = jnp.asarray(x, arr.dtype)
    if mask is not None:
      x = jnp.where(mask, x, jax.lax.dynamic_index_in_dim(arr, i, 0, keepdims=False))
    return jax.lax.dynamic_update_index_in_dim(arr, x, i, 0)

  step = jnp.int32(1) if mask is None else jnp.asarray(mask).astype(jnp.int32)
  return buf.replace(
      obs=put(buf.obs, obs), action=put(buf.action, action), reward=put(buf.reward, reward),
      next_obs=put(buf.next_obs, next_obs), terminated=put(buf.terminated, terminated),
      truncated=put(buf.truncated, truncated), ptr=(i + step) % cap,
      size=jnp.minimum(buf.size + step, cap))


def sample(buf: Buffer, key: jax.Array, batch_size: int) -> Batch:
  """``batch_size`` transitions drawn uniformly with replacement from the filled slots.

  Like the TD3 reference buffer (``randint(0, size)``). An empty buffer returns slot 0 (zeros):
  the training loop never samples before its first insertion.
  """
  idx = jax.random.randint(key, (batch_size,), 0, jnp.maximum(buf.size, 1))
  take = lambda arr: jnp.take(arr, idx, axis=0)
  return Batch(obs=take(buf.obs), action=take(buf.action), reward=take(buf.reward),
               next_obs=take(buf.next_obs), terminated=take(buf.terminated),
               truncated=take(buf.truncated))
