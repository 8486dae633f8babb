"""The environment-design factors as one pytree of options.

Two kinds of option, split the way rejax splits its config:

* ``EnvConfig`` (static, hashable): what changes array shapes or program structure -- the robot,
  which observation features are present, torque vs PD actions, the episode length.
  A change of config is a new compiled program.
* ``EnvParams`` (traced pytree): every scalar factor. Each leaf may differ across a vmapped batch,
  so ``jax.vmap(env.step_state, in_axes=(0, 0, 0))`` runs several conditions in one program.
"""
from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
from flax import struct

CONTROL_MODES = ("torque", "pd")


@dataclasses.dataclass(frozen=True)
class EnvConfig:
  """Static options of an env (changing one recompiles)."""

  robot: str = "hopper"
  episode_length: int = 1000      # the originals' gym time limit, in env steps
  contacts: bool = True           # foot contact flags in the observation
  joint_positions: bool = False   # append each actuated joint's Cartesian position - torso COM
  phase: bool = False             # append (sin, cos) of 2 pi t / phase_period (last entries)
  control: str = "torque"         # "torque": a -> power*power_coef*clip(a); "pd": a -> target angle
  substeps: int = 4               # physics steps per env step (Bullet's frame_skip)
  action_repeat: int = 1          # env steps each action is held for (one agent step)

  def __post_init__(self):
    if not isinstance(self.episode_length, int) or self.episode_length < 1:
      raise ValueError(f"episode_length must be an int >= 1, got {self.episode_length!r}")
    for flag in ("contacts", "joint_positions", "phase"):
      if not isinstance(getattr(self, flag), bool):
        raise ValueError(f"{flag} must be True or False, got {getattr(self, flag)!r}")
    if self.control not in CONTROL_MODES:
      raise ValueError(f"control must be one of {CONTROL_MODES}, got {self.control!r}")
    if not isinstance(self.action_repeat, int) or self.action_repeat < 1:
      raise ValueError(f"action_repeat must be an int >= 1, got {self.action_repeat!r}")
    if not isinstance(self.substeps, int) or self.substeps < 1:
      raise ValueError(f"substeps must be an int >= 1, got {self.substeps!r}")


@struct.dataclass
class EnvParams:
  """Traced factors of an env (scalars; may differ across a vmapped batch).

  torque_scale:   multiplier lambda on every joint's torque limit (1 = the original).
  init_noise:     half-width of the original initial-state noise, joints ~ U(-n, n) rad (0.1).
  kappa:          initial-state factor in [0, 1]; 0 = the original U(-init_noise, init_noise),
                  otherwise each actuated joint ~ U(kappa*lo, kappa*hi) of its range.
  survival_bonus: the alive reward's positive value (1, or 2 for Humanoid, in the originals).
  pd_kp, pd_kd:   PD gains (control="pd") relative to each joint's torque limit L:
                  tau = clip(L (pd_kp (target - q) - pd_kd qdot), -L', L'), L' = torque_scale L.
                  Defaults 5 /rad and 0.5 s/rad: the torque saturates at 0.2 rad of error (a
                  tenth of a typical 2 rad range), and kd / kp = 0.1 s damps a joint over about
                  6 control steps, so targets are reached within a few steps without ringing.
  phase_period:   T (seconds) of the phase variable phi = 2 pi t / T (config.phase), t the
                  episode time; estimate T from a trained controller with
                  ``observation.estimate_period``.
  """

  torque_scale: jax.Array = 1.0
  init_noise: jax.Array = 0.1
  kappa: jax.Array = 0.0
  survival_bonus: jax.Array = 1.0
  pd_kp: jax.Array = 5.0
  pd_kd: jax.Array = 0.5
  phase_period: jax.Array = 1.0


PARAM_RANGES = {
    "torque_scale": (0.0, math.inf, "a finite number > 0"),
    "init_noise": (0.0, math.inf, "a finite number >= 0"),
    "kappa": (0.0, 1.0, "a number in [0, 1]"),
    "survival_bonus": (-math.inf, math.inf, "a finite number"),
    "pd_kp": (0.0, math.inf, "a finite number >= 0"),
    "pd_kd": (0.0, math.inf, "a finite number >= 0"),
    "phase_period": (0.0, math.inf, "a finite number > 0 (seconds)"),
}


def make_params(**values) -> EnvParams:
  """Builds EnvParams from python scalars (or arrays, for a batch), checking each value's range.

  Raises a ValueError that names the bad value and what is allowed.
  """
  fields = {f.name for f in dataclasses.fields(EnvParams)}
  unknown = set(values) - fields
  if unknown:
    raise ValueError(f"unknown env factor(s) {sorted(unknown)}; known: {sorted(fields)}")
  out = {}
  for name, v in values.items():
    arr = jnp.asarray(v, dtype=jnp.float32)
    if not isinstance(v, jax.core.Tracer):
      lo, hi, what = PARAM_RANGES[name]
      a = jax.device_get(arr)
      ok = bool(jnp.all(jnp.isfinite(a))) and bool(jnp.all(a >= lo)) and bool(jnp.all(a <= hi))
      if name in ("torque_scale", "phase_period"):
        ok = ok and bool(jnp.all(a > 0))
      if not ok:
        raise ValueError(f"{name} must be {what}, got {v!r}")
    out[name] = arr
  defaults = EnvParams()
  full = {f: jnp.asarray(getattr(defaults, f), jnp.float32) for f in fields}
  full.update(out)
  return EnvParams(**full)
