"""Deterministic test episodes (the evaluations of the training program and of a saved run).

``run_episodes`` is pure and jittable (the TD3 training program calls it at every evaluation):
M episodes in parallel (vmap), each episode's reward summed until its first ending (later steps
are masked out).
"""
from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp

from envdesign_jax.td3 import repeat as repeat_lib


def run_episodes(env, params, policy: Callable[[jax.Array], jax.Array], key: jax.Array,
                 n_episodes: int, max_steps: int, early_exit: bool | None = None,
                 repeat=None, max_env_steps: int | None = None):
  """Runs ``n_episodes`` deterministic episodes of ``policy`` (obs [obs] -> action [act]).

  Returns (returns [M], lengths [M] int32): each episode's summed reward and its env-step count
  (``state.t`` at its first terminated/truncated step, or at ``max_steps`` if it never ended).
  Actions are clipped to [-1, 1] before the env sees them.

  ``early_exit``: stop once every episode has ended (a while_loop: the default on the CPU,
  where its predicate costs nothing) or always step ``max_steps`` times (a fixed-length scan:
  the default elsewhere, since on a GPU a while_loop reads its predicate back to the host at
  every step). Both give the same numbers: steps after an episode's end are masked out.

  ``repeat`` (a traced int scalar, with an env of action_repeat 1 that holds actions one env
  step at a time: hold_begin / hold_step / hold_end): the policy acts every ``repeat`` env
  steps, each action held as an env of action_repeat ``repeat`` holds it (the same numbers),
  for at most ``max_steps`` agent steps within ``max_env_steps`` env steps (the loop's length).
  """
  if repeat is not None:
    return _held_episodes(env, params, policy, key, n_episodes, max_steps, early_exit, repeat,
                          max_env_steps)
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


def _held_episodes(env, params, policy, key, n_episodes, max_steps, early_exit, repeat,
                   max_env_steps):
  """run_episodes with the action held for ``repeat`` env steps, stepped by env steps."""
  if early_exit is None:
    early_exit = jax.default_backend() == "cpu"
  repeat_lib.check_env(env)
  if n_episodes < 1 or max_steps < 1 or not max_env_steps or max_env_steps < 1:
    raise ValueError(f"n_episodes, max_steps and max_env_steps must be >= 1, got {n_episodes}, "
                     f"{max_steps}, {max_env_steps}")
  k = jnp.asarray(repeat, jnp.int32)
  keys = jax.random.split(key, n_episodes)
  s0 = jax.vmap(env.reset_state, in_axes=(None, 0))(params, keys)
  a0 = jnp.zeros((n_episodes, env.action_size), jnp.float32)
  m = lambda x: jnp.broadcast_to(x, (n_episodes,) + jnp.shape(x))
  hold0 = jax.vmap(env.hold_begin)(s0)
  zi = jnp.zeros((n_episodes,), jnp.int32)
  carry0 = (s0, jnp.zeros((n_episodes,), jnp.float32), zi, m(jnp.asarray(False)), zi, a0, hold0,
            zi, jnp.zeros((), jnp.int32))

  def step_one(s, ret, length, done, pos, action, hold, n):
    choose = pos == 0
    a = jnp.where(choose, jnp.clip(policy(s.obs), -1.0, 1.0), action)
    hold = jax.tree.map(lambda b, h: jnp.where(choose, b, h), env.hold_begin(s), hold)
    s, hold = env.hold_step(params, s, a, hold)
    end = env.hold_end(s, hold)
    fin = (pos == k - 1) | hold[1]               # the hold is over: its agent step is done
    live = ~done & fin
    ret = ret + jnp.where(live, end.reward, 0.0)
    length = jnp.where(live, end.t, length)
    n = n + fin.astype(jnp.int32)
    over = ((end.terminated + end.truncated) > 0) | (n >= max_steps)
    return s, ret, length, done | (fin & over), jnp.where(fin, 0, pos + 1), a, hold, n

  def body(c):
    *per, i = c
    return (*jax.vmap(step_one)(*per), i + 1)

  if early_exit:
    def cond(c):
      return (c[-1] < max_env_steps) & ~jnp.all(c[3])
    out = jax.lax.while_loop(cond, body, carry0)
  else:
    out = jax.lax.scan(lambda c, _: (body(c), None), carry0, None, length=max_env_steps)[0]
  return out[1], out[2]
