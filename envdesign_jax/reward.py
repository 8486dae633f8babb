"""The originals' five reward terms (WalkerBaseBulletEnv.step), each a pure function."""
from __future__ import annotations

import jax.numpy as jnp

from envdesign_jax.observation import WALK_TARGET

ELECTRICITY_COST = -2.0
STALL_TORQUE_COST = -0.1
JOINTS_AT_LIMIT_COST = -0.1
TERMS = ("alive", "progress", "electricity", "joints_at_limit", "feet_collision")


def is_alive(spec, z, pitch, feet_contact):
  """The alive rule of ``spec`` (bool scalar); feet_contact are the lagged flags."""
  ok = jnp.asarray(True)
  if spec.alive_z_min is not None:
    ok = ok & (z > spec.alive_z_min)
  if spec.alive_pitch_max is not None:
    ok = ok & (jnp.abs(pitch) < spec.alive_pitch_max)
  for i in spec.alive_forbidden_feet:
    ok = ok & (feet_contact[i] == 0)
  return ok


def progress(xy_old, xy_new, dt):
  """potential(new) - potential(old), with potential = -distance_to_target / dt.

  The distance difference is computed as (|T-a|^2 - |T-b|^2) / (|T-a| + |T-b|): exact in
  float32, where subtracting two distances of about 1000 m would lose 4 digits.
  """
  t = jnp.asarray(WALK_TARGET)
  d_old = jnp.linalg.norm(t - xy_old)
  d_new = jnp.linalg.norm(t - xy_new)
  diff_sq = jnp.dot(xy_old - xy_new, 2.0 * t - xy_old - xy_new)  # d_new^2 - d_old^2
  return -diff_sq / (d_old + d_new) / dt


def electricity(action, joint_speed, cost_scale):
  """-2 mean|a * 0.1 qdot| - 0.1 mean(a^2), scaled (Humanoid x4.25); ``a`` the raw action."""
  return cost_scale * (ELECTRICITY_COST * jnp.mean(jnp.abs(action * joint_speed))
                       + STALL_TORQUE_COST * jnp.mean(jnp.square(action)))


def joints_at_limit(joint_pos_scaled):
  """-0.1 per actuated joint whose scaled position is beyond +-0.99."""
  return JOINTS_AT_LIMIT_COST * jnp.sum(jnp.abs(joint_pos_scaled) > 0.99).astype(jnp.float32)
