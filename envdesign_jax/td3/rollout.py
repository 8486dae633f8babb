"""Deterministic test episodes (the evaluations of the training program and of a saved run).

``run_episodes`` is pure and jittable (the TD3 training program calls it at every evaluation):
M episodes in parallel (vmap), each episode's reward summed until its first ending (later steps
are masked out).
"""
from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp


def run_episodes(env, params, policy: Callable[[jax.Array], jax.Array], key: jax.Array,
                 n_episodes: int, max_steps: int, early_exit: bool | None = None):
  """Runs ``n_episodes`` deterministic episodes of ``policy`` (obs [obs] -> action [act]).

  Returns (returns [M], lengths [M] int32): each episode's summed reward and its env-step count
  (``state.t`` at its first terminated/truncated step, or at ``max_steps`` if it never ended).
  Actions are clipped to [-1, 1] before the env sees them.

  ``early_exit``: stop once every episode has ended (a while_loop: the default on the CPU,
  where its predicate costs nothing) or always step ``max_steps`` times (a fixed-length scan:
  the default elsewhere, since on a GPU a while_loop reads its predicate back to the host at
  every step). Both give the same numbers: steps after an episode's end are masked out.
  """
  if early_exit is None:
    early_exit = jax.default_backend() == "cpu"
  if n_episodes < 1 or max_steps < 1:
    raise ValueError(f"n_episodes and max_steps must be >= 1, got {n_episodes}, {max_steps}")
  keys = jax.random.split(key, n_episodes)
  s0 = jax.vmap(env.reset_state, in_axes=(None, 0))(params, keys)
  zeros = jnp.zeros((n_episodes,), jnp.float32)
  carry0 = (s0, zeros, jnp.zeros((n_episodes,), jnp.int32), jnp.zeros((n_episodes,), bool),
            jnp.zeros((), jnp.int32))

  def step_one(s, done, ret, length):
    a = jnp.clip(policy(s.obs), -1.0, 1.0)
    s2 = env.step_state(params, s, a)
    live = ~done
    ret = ret + jnp.where(live, s2.reward, 0.0)
    ended = (s2.terminated + s2.truncated) > 0
    length = jnp.where(live, s2.t, length)
    return s2, done | ended, ret, length

  def body(c, _):
    s, ret, length, done, i = c
    s, done, ret, length = jax.vmap(step_one)(s, done, ret, length)
    return (s, ret, length, done, i + 1), None

  if early_exit:
    def cond(c):
      _, _, _, done, i = c
      return (i < max_steps) & ~jnp.all(done)
    _, ret, length, _, _ = jax.lax.while_loop(cond, lambda c: body(c, None)[0], carry0)
  else:
    (_, ret, length, _, _), _ = jax.lax.scan(body, carry0, None, length=max_steps)
  return ret, length
