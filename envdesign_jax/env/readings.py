"""What the originals read off Bullet, read off MJX data: poses, velocities, joints, foot contacts.

Bullet's ``getLinkState`` returns link poses cached at the start of the last physics substep (one
substep late) and the link velocity rotated by R_lag R_cur^T; the floating base
(``getBasePositionAndOrientation`` / ``getBaseVelocity``) and the joint states are current. MJX
computes poses at the start of each ``mjx.step``, so the data the last substep leaves (``d_lag``)
holds Bullet's lagged configuration, and ``refresh(model, d_lag)`` the current one (PARITY.md,
note A).
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
from mujoco import mjx

from envdesign_jax import observation
from envdesign_jax.env.model import CONTACT_DIST, Model

__all__ = ["CONTACT_DIST", "Readings", "feet_contact", "joint_xyz", "kinematic_readings",
           "refresh"]

# A foot counts as touching the floor when MuJoCo's signed distance is below that foot geom's flag
# distance (Model.geom_flag_dist: the foot geoms' margin = gap in the asset, Bullet's contact
# breaking threshold of the link, issue 11); geoms without margin = gap use CONTACT_DIST (0 m).


class Readings(NamedTuple):
  """The kinematic readings of one state, as the originals' ``calc_state`` takes them."""

  torso_xyz: jax.Array     # [3] torso COM (world)
  rpy: tuple               # (roll, pitch, yaw) of the torso's inertial frame
  torso_vel: jax.Array     # [3] torso COM linear velocity (world)
  body_xy: jax.Array       # [2] mean x, y of the parts (the progress potential's point)
  joints: jax.Array        # [2 n] interleaved (scaled position, 0.1 qdot) per actuated joint
  joint_pos: jax.Array     # [n] scaled joint positions 2 (q - mid) / (hi - lo)
  joint_speed: jax.Array   # [n] 0.1 qdot (Bullet's joint speed)


def refresh(model: Model, d):
  """Positions, com frames and velocities for the current qpos/qvel (no collision, no solve)."""
  mx = model.mx
  return mjx.com_vel(mx, mjx.com_pos(mx, mjx.kinematics(mx, d)))


def kinematic_readings(model: Model, d, d_lag=None) -> Readings:
  """The readings of ``d`` (refreshed to the current qpos/qvel) with link poses from ``d_lag``
  (the data as the last mjx.step left it; ``d`` itself at a reset): see the module docstring."""
  m = model
  d_lag = d if d_lag is None else d_lag
  vel_cur = observation.point_velocity(d.cvel[m.torso], d.subtree_com[m.torso_root],
                                       d.xipos[m.torso])
  parts = d_lag.site_xpos[m.part_sites, :2]
  if m.floating:
    torso_xyz, rot, vel = d.xipos[m.torso], d.ximat[m.torso], vel_cur
    if m.torso_part >= 0:
      parts = parts.at[m.torso_part].set(d.site_xpos[m.part_sites[m.torso_part], :2])
  else:
    torso_xyz, rot = d_lag.xipos[m.torso], d_lag.ximat[m.torso]
    vel = rot @ (d.ximat[m.torso].T @ vel_cur)
  rpy = observation.euler_from_matrix(rot)
  body_xy = jnp.mean(parts, axis=0)
  q = d.qpos[m.act_qpos]
  qdot = d.qvel[m.act_dof] / m.act_axis_norm   # Bullet's joint speed (physics.py, axis norm)
  joints, pos_scaled, speed = observation.joint_features(q, qdot, m.act_lo, m.act_hi)
  return Readings(torso_xyz, rpy, vel, body_xy, joints, pos_scaled, speed)


def feet_contact(model: Model, d):
  """[n_feet] 1.0 where a foot touches the floor in ``d``'s contacts (those of the last collision
  pass): signed distance below the geom's flag distance, as Bullet keeps a manifold point (and the
  originals flag the foot) below the link's contact breaking threshold."""
  m = model
  c = d._impl.contact
  if c.dist.shape[0] == 0:
    return jnp.zeros((m.foot_of_geom.shape[1],), jnp.float32)
  g1, g2 = c.geom1, c.geom2
  with_floor = (g1 == m.floor_geom) | (g2 == m.floor_geom)
  other = jnp.where(g1 == m.floor_geom, g2, g1)
  touching = c.dist < jnp.asarray(m.geom_flag_dist)[other]
  hit = (touching & with_floor)[:, None] & jnp.asarray(m.foot_of_geom)[other]
  return jnp.any(hit, axis=0).astype(jnp.float32)


def joint_xyz(model: Model, d_lag, torso_xyz):
  """[3 n] world position of each actuated joint (its anchor, where PyBullet puts the joint's
  link frame, read one substep late like every link) minus the torso COM."""
  return (d_lag.xanchor[model.act_jnt] - torso_xyz).reshape(-1)
