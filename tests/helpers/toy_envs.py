"""Toy envs: tiny pure-JAX envs with known answers, for testing the agent (test code, not part
of the package). Each meets ``envdesign_jax.env_protocol.Env``: ``observation_size``,
``action_size``, ``action_repeat``, ``episode_length``, ``default_params`` and the pure methods
``reset_state``, ``step_state`` and ``autoreset_step -> (state, envdesign_jax.env.Transition)``:

* ``ConstantReward``: one-step episodes, reward ``params.reward`` whatever the action: Q = r.
* ``OneStep``: one-step episodes, obs s in {-1, +1}, reward s - (a - s/2)^2: Q(s, a) is that
  reward, the best action is s/2.
* ``DiscountedChain``: reward r every step, obs [t / T], never falls, time limit T (or a natural
  ending at T with ``terminal = 1``); T and terminal are traced params, so one program covers
  several chains. With infinite bootstrap Q = r / (1 - gamma); with the time limit terminal
  Q(t) = r (1 - gamma^(T - t)) / (1 - gamma). T = 1 with terminal = 1 is a one-step
  constant-reward env again.
* ``PointMass``: a velocity-controlled point in the plane, reward -|p|, 50-step episodes; a
  policy that heads for the origin scores far above random actions (the learning smoke test).
"""
from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
from flax import struct

from envdesign_jax.env import Transition


@struct.dataclass
class ToyState:
  """obs [obs]; reward []; terminated, truncated [] float32 0/1; t [] int32; key; info {}."""

  obs: jax.Array
  reward: jax.Array
  terminated: jax.Array
  truncated: jax.Array
  t: jax.Array
  key: jax.Array
  info: dict
  pos: jax.Array  # the hidden physical state (PointMass position; the obs for the others)


@struct.dataclass
class ToyParams:
  """Traced toy factors: reward (scale), action_scale (PointMass speed), length and terminal
  (DiscountedChain: its time limit T, and 1 if the ending at T is a natural one)."""

  reward: jax.Array = 1.0
  action_scale: jax.Array = 1.0
  length: jax.Array = 1.0
  terminal: jax.Array = 0.0


def _f(x):
  return jnp.asarray(x, jnp.float32)


class _ToyEnv:
  observation_size: int = 1
  action_size: int = 1
  action_repeat: int = 1
  episode_length: int = 1

  @property
  def default_params(self) -> ToyParams:
    return ToyParams(reward=_f(1.0), action_scale=_f(1.0), length=_f(self.episode_length),
                       terminal=_f(0.0))

  def _time_limit(self, params, t):
    return t >= self.episode_length

  def _first_obs(self, params, key):
    raise NotImplementedError

  def _step(self, params, state, action):
    """Returns (next pos, obs, reward, fell)."""
    raise NotImplementedError

  def reset_state(self, params, key) -> ToyState:
    key, sub = jax.random.split(key)
    pos, obs = self._first_obs(params, sub)
    z = _f(0.0)
    return ToyState(obs=obs, reward=z, terminated=z, truncated=z, t=jnp.zeros((), jnp.int32),
                      key=key, info={"reward": z}, pos=pos)

  def step_state(self, params, state, action) -> ToyState:
    action = jnp.asarray(action, jnp.float32)
    if action.shape != (self.action_size,):
      raise ValueError(f"action must have shape ({self.action_size},), got {action.shape}")
    pos, obs, r, fell = self._step(params, state, action)
    t = state.t + 1
    terminated = fell
    truncated = self._time_limit(params, t) & ~terminated
    return state.replace(obs=obs, reward=_f(r), terminated=_f(terminated),
                         truncated=_f(truncated), t=t, info={"reward": _f(r)}, pos=pos)

  def autoreset_step(self, params, state, action):
    s = self.step_state(params, state, action)
    tr = Transition(obs=s.obs, reward=s.reward, terminated=s.terminated,
                         truncated=s.truncated, info=s.info)
    done = (s.terminated + s.truncated) > 0
    fresh = self.reset_state(params, s.key)
    return jax.tree.map(lambda a, b: jnp.where(done, a, b), fresh, s), tr


class ConstantReward(_ToyEnv):
  """One-step episodes with reward ``params.reward``: Q(s, a) = r."""

  def _first_obs(self, params, key):
    return jnp.ones((1,)), jnp.ones((1,))

  def _step(self, params, state, action):
    return state.pos, state.obs, params.reward, jnp.asarray(True)


class OneStep(_ToyEnv):
  """One-step episodes, s in {-1, +1}, reward r * (s - (a - s/2)^2): Q depends on s and a."""

  def _first_obs(self, params, key):
    s = jnp.where(jax.random.bernoulli(key), 1.0, -1.0) * jnp.ones((1,))
    return s, s

  def _step(self, params, state, action):
    s = state.obs[0]
    r = params.reward * (s - (action[0] - 0.5 * s) ** 2)
    return state.pos, state.obs, r, jnp.asarray(True)


class DiscountedChain(_ToyEnv):
  """Reward ``params.reward`` per step, obs [t / T], an ending at T = ``params.length`` (a fall
  if ``params.terminal``, else the time limit). ``max_length`` caps T for evaluations."""

  def __init__(self, length: int = 5, terminal_end: bool = False, max_length: int = 1000):
    if not 1 <= length <= max_length:
      raise ValueError(f"length must be in [1, max_length={max_length}], got {length}")
    self.length, self.terminal_end, self.episode_length = length, terminal_end, max_length

  @property
  def default_params(self) -> ToyParams:
    return super().default_params.replace(length=_f(self.length),
                                          terminal=_f(1.0 if self.terminal_end else 0.0))

  def _time_limit(self, params, t):
    return (t >= params.length) | (t >= self.episode_length)

  def _first_obs(self, params, key):
    return jnp.zeros((1,)), jnp.zeros((1,))

  def _step(self, params, state, action):
    t = state.t + 1
    obs = jnp.full((1,), t / params.length, jnp.float32)
    fell = (t >= params.length) & (params.terminal > 0)
    return obs, obs, params.reward, fell


class PointMass(_ToyEnv):
  """A point in [-1, 1]^2 moved by 0.1 * action_scale * a per step, reward -|p'|, T = 50."""

  observation_size = 2
  action_size = 2

  def __init__(self, length: int = 50):
    self.episode_length = length

  def _first_obs(self, params, key):
    p = jax.random.uniform(key, (2,), minval=-1.0, maxval=1.0)
    return p, p

  def _step(self, params, state, action):
    a = jnp.clip(action, -1.0, 1.0)
    p = jnp.clip(state.pos + 0.1 * params.action_scale * a, -1.0, 1.0)
    r = -jnp.sqrt(jnp.sum(p ** 2) + 1e-12) * params.reward
    return p, p, r, jnp.asarray(False)


TOY_ENVS = {"constant": ConstantReward, "one_step": OneStep, "chain": DiscountedChain,
            "point_mass": PointMass}


@functools.cache
def make_toy(name: str, **kwargs):
  """The toy env ``name`` (constant, one_step, chain, point_mass). The same arguments give the
  same object, so tests that pass it to the runner share its compiled program."""
  if name not in TOY_ENVS:
    raise ValueError(f"unknown toy env {name!r}; known: {sorted(TOY_ENVS)}")
  return TOY_ENVS[name](**kwargs)
