"""What the gymnasium envs share: one compiled reset/step per static env config (so every
gymnasium env of that config, whatever its traced factors, reuses the same programs), the spaces,
and the host-side conversions (numpy out, one transfer per call)."""
from __future__ import annotations

import dataclasses
import functools

import gymnasium
import jax
import numpy as np

from envdesign_jax.env.locomotion import LocomotionEnv
from envdesign_jax.factors import EnvConfig, make_params
from envdesign_jax.observation import OBS_CLIP


@dataclasses.dataclass(frozen=True)
class Programs:
  """The jitted pure functions of one EnvConfig; ``params`` is always an argument (traced)."""

  env: LocomotionEnv
  reset: object         # (params, key) -> EnvState
  step: object          # (params, state, action) -> EnvState
  vreset: object        # (params, keys [n]) -> EnvState [n]
  vstep: object         # (params, states [n], actions [n]) -> (next [n], Transition [n])


@functools.cache
def programs(config: EnvConfig) -> Programs:
  """The compiled functions of ``config`` (built once per process and config)."""
  env = LocomotionEnv(config, make_params())
  return Programs(env=env, reset=jax.jit(env.reset_state), step=jax.jit(env.step_state),
                  vreset=jax.jit(jax.vmap(env.reset_state, in_axes=(None, 0))),
                  vstep=jax.jit(jax.vmap(env.autoreset_step, in_axes=(None, 0, 0))))


def observation_space(env: LocomotionEnv) -> gymnasium.spaces.Box:
  """The observation: float32, clipped to [-5, 5] by the env as by the originals."""
  return gymnasium.spaces.Box(-OBS_CLIP, OBS_CLIP, (env.observation_size,), np.float32)


def action_space(env: LocomotionEnv) -> gymnasium.spaces.Box:
  """The action: float32 in [-1, 1] per actuated joint (torques, or PD targets over the range)."""
  return gymnasium.spaces.Box(-1.0, 1.0, (env.action_size,), np.float32)


def rng_key(np_random: np.random.Generator) -> jax.Array:
  """The jax key of the next reset, drawn from the env's gymnasium generator (so
  ``reset(seed=s)`` fixes it and a reset without a seed draws a fresh one)."""
  return jax.random.PRNGKey(int(np_random.integers(0, 2**31 - 1)))


def check_actions(action, shape: tuple[int, ...], robot: str) -> np.ndarray:
  """The action as a float32 array of ``shape``, or a ValueError naming what came."""
  a = np.asarray(action, dtype=np.float32)
  if a.shape != shape:
    raise ValueError(f"{robot}: action must have shape {shape}, got {a.shape}")
  return a


def fresh_copy(tree):
  """Host numpy copies of a pytree of device arrays (new arrays every call, in one transfer)."""
  return jax.tree.map(lambda x: np.array(x, copy=True), jax.device_get(tree))
