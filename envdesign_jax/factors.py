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
import numpy as np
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
  contact_flags:  1 = the foot contact flags are observed (config.contacts), 0 = they read 0:
                  "contacts removed" as a traced switch, so that runs with and without them
                  share a program. The physics, reward and endings still see the real contacts;
                  TD3 sizes the first layers' init to the inputs a run observes
                  (td3.networks.Networks.init), so a run at 0 trains as one on an env without
                  the flags (config.contacts=False).
  """

  torque_scale: jax.Array = 1.0
  init_noise: jax.Array = 0.1
  kappa: jax.Array = 0.0
  survival_bonus: jax.Array = 1.0
  pd_kp: jax.Array = 5.0
  pd_kd: jax.Array = 0.5
  phase_period: jax.Array = 1.0
  contact_flags: jax.Array = 1.0


PARAM_RANGES = {
    "torque_scale": (0.0, math.inf, "a finite number > 0"),
    "init_noise": (0.0, math.inf, "a finite number >= 0"),
    "kappa": (0.0, 1.0, "a number in [0, 1]"),
    "survival_bonus": (-math.inf, math.inf, "a finite number"),
    "pd_kp": (0.0, math.inf, "a finite number >= 0"),
    "pd_kd": (0.0, math.inf, "a finite number >= 0"),
    "phase_period": (0.0, math.inf, "a finite number > 0 (seconds)"),
    "contact_flags": (0.0, 1.0, "0 or 1 (a switch)"),
}


def check_values(values: dict, what: str = "env factor") -> None:
  """Raises a ValueError naming the first value of ``values`` ({factor: scalar or array}) that is
  unknown or outside its range (PARAM_RANGES); traced values (inside jit) are not checked."""
  fields = {f.name for f in dataclasses.fields(EnvParams)}
  unknown = set(values) - fields
  if unknown:
    raise ValueError(f"unknown {what}(s) {sorted(unknown)}; known: {sorted(fields)}")
  for name, v in values.items():
    if isinstance(v, jax.core.Tracer):
      continue
    try:
      a = np.asarray(jax.device_get(v), dtype=np.float64)
    except (TypeError, ValueError):
      raise ValueError(f"{name} must be {PARAM_RANGES[name][2]}, got {v!r}") from None
    lo, hi, allowed = PARAM_RANGES[name]
    ok = bool(np.all(np.isfinite(a))) and bool(np.all(a >= lo)) and bool(np.all(a <= hi))
    if name in ("torque_scale", "phase_period"):
      ok = ok and bool(np.all(a > 0))
    if name == "contact_flags":
      ok = ok and bool(np.all((a == 0) | (a == 1)))
    if not ok:
      shown = v if isinstance(v, (int, float, str)) else a.tolist()
      raise ValueError(f"{name} must be {allowed}, got {shown!r}")


def _checked_replace(self, **updates) -> EnvParams:
  """``dataclasses.replace`` with every concrete new value range-checked (check_values)."""
  check_values(updates)
  return dataclasses.replace(self, **updates)


# EnvParams.replace checks what it sets (flax's struct.dataclass installs an unchecked one): a
# batch built as in the README, ``batch.replace(kappa=...)``, refuses out-of-range values
EnvParams.replace = _checked_replace

def make_params(**values) -> EnvParams:
  """Builds EnvParams from python scalars (or arrays, for a batch), checking each value's range.

  Raises a ValueError that names the bad value and what is allowed.
  """
  check_values(values)
  defaults = EnvParams()
  full = {f.name: jnp.asarray(getattr(defaults, f.name), jnp.float32)
          for f in dataclasses.fields(EnvParams)}
  full.update({k: jnp.asarray(v, jnp.float32) for k, v in values.items()})
  return EnvParams(**full)


def with_values(params: EnvParams, **values) -> EnvParams:
  """``params`` with ``values`` set, each range-checked (the checked ``params.replace``)."""
  check_values(values)
  return params.replace(**{k: jnp.asarray(v, jnp.float32) for k, v in values.items()})


EnvParams.with_values = with_values     # params.with_values(kappa=0.5)


def batch_params(env_or_params, n: int | None = None, **values) -> EnvParams:
  """A batch of params for vmap: ``env.default_params`` (or ``params``) with every leaf broadcast
  to a leading axis of ``n`` (default: the length of the given values), and ``values`` (each a
  scalar or [n] sequence) set, range-checked::

      batch = batch_params(env, kappa=[0.0, 0.5, 1.0])          # 3 conditions
      batch = batch_params(env, 16, torque_scale=jnp.linspace(0.6, 1.6, 16))
  """
  params = getattr(env_or_params, "default_params", env_or_params)
  check_values(values)
  arrays = {k: jnp.asarray(v, jnp.float32) for k, v in values.items()}
  for k, a in arrays.items():
    if a.ndim > 1:
      raise ValueError(f"batch_params: {k} must be a scalar or a 1-d sequence, got shape "
                       f"{a.shape}")
  sizes = {a.shape[0] for a in arrays.values() if a.ndim == 1}
  if n is not None:
    sizes.add(int(n))
  if len(sizes) != 1:
    raise ValueError(f"batch_params: the batch size must be given (n) or be the one length of "
                     f"the values, got lengths {sorted(sizes) or 'none'}")
  size = sizes.pop()
  if size < 1:
    raise ValueError(f"batch_params: the batch size must be >= 1, got {size}")
  full = {f.name: getattr(params, f.name) for f in dataclasses.fields(params)}
  full.update(arrays)
  return EnvParams(**{k: jnp.broadcast_to(jnp.asarray(v, jnp.float32), (size,))
                      for k, v in full.items()})
