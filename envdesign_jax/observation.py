"""What the agent sees: the originals' ``calc_state`` recomputed from MJX data.

PyBullet reports a link's pose as its centre of mass and inertial-frame orientation
(``getLinkState``'s first two entries); the port reads the same points from MuJoCo as
``xipos`` / ``ximat`` of the body, whose explicit ``<inertial>`` frames are copied from PyBullet.
"""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np

WALK_TARGET = (1000.0, 0.0)   # walk_target_x, walk_target_y of WalkerBase
OBS_CLIP = 5.0


def euler_from_matrix(mat):
  """Roll, pitch, yaw of a 3x3 rotation, as pybullet.getEulerFromQuaternion computes them.

  R = Rz(yaw) Ry(pitch) Rx(roll); pitch is clamped to +-pi/2 where |sin(pitch)| >= 0.99999.
  """
  sarg = -mat[2, 0]
  pitch = jnp.where(sarg <= -0.99999, -0.5 * jnp.pi,
                    jnp.where(sarg >= 0.99999, 0.5 * jnp.pi,
                              jnp.arcsin(jnp.clip(sarg, -1.0, 1.0))))
  roll = jnp.arctan2(mat[2, 1], mat[2, 2])
  yaw = jnp.arctan2(mat[1, 0], mat[0, 0])
  return roll, pitch, yaw


def point_velocity(cvel, subtree_com_root, point):
  """World linear velocity of ``point`` fixed on a body, from MuJoCo's com-based ``cvel``."""
  return cvel[3:] + jnp.cross(cvel[:3], point - subtree_com_root)


def joint_features(q, qdot, lo, hi):
  """[2(q - mid)/(hi - lo), 0.1 qdot] per actuated joint, shape [2 * n]; also the two halves."""
  pos = 2.0 * (q - 0.5 * (lo + hi)) / (hi - lo)
  speed = 0.1 * qdot
  return jnp.stack([pos, speed], axis=-1).reshape(-1), pos, speed


def base_features(torso_z, initial_z, body_xy, rpy, torso_vel):
  """The eight ``more`` entries of calc_state: height, angle to target, velocity, roll, pitch."""
  roll, pitch, yaw = rpy
  theta = jnp.arctan2(WALK_TARGET[1] - body_xy[1], WALK_TARGET[0] - body_xy[0])
  angle_to_target = theta - yaw
  c, s = jnp.cos(-yaw), jnp.sin(-yaw)
  vx = c * torso_vel[0] - s * torso_vel[1]
  vy = s * torso_vel[0] + c * torso_vel[1]
  vz = torso_vel[2]
  return jnp.stack([torso_z - initial_z, jnp.sin(angle_to_target), jnp.cos(angle_to_target),
                    0.3 * vx, 0.3 * vy, 0.3 * vz, roll, pitch])


def assemble(more, joints, feet_contact, extra=None):
  """Concatenates the features (contacts and extra optional) and clips to [-5, 5] as the
  originals do."""
  parts = [more, joints] + [x for x in (feet_contact, extra) if x is not None]
  return jnp.clip(jnp.concatenate(parts), -OBS_CLIP, OBS_CLIP)


def phase_features(t, control_dt, period):
  """[sin phi, cos phi], phi = 2 pi (t control_dt) / period: the study's phase variable."""
  phi = 2.0 * jnp.pi * (t.astype(jnp.float32) * control_dt) / period
  return jnp.stack([jnp.sin(phi), jnp.cos(phi)])


def estimate_period(signal, dt: float) -> float:
  """The gait period T (seconds) of a trained controller, from a trace of one of its signals
  (e.g. a hip angle over a deterministic test episode, sampled every ``dt`` seconds).

  Method: remove the mean, take the autocorrelation, and return the lag of the highest point of
  its first positive lobe after the first zero crossing (the first full repeat of the gait),
  refined to sub-sample precision by a parabola through that peak and its neighbours. Raises
  if no repeat is found, or if the only one lies past half the trace: a period needs two full
  cycles in the trace, and the autocorrelation at a lag near the trace's length rests on a
  handful of samples (a drifting angle then reads as a "period" as long as the episode).
  """
  x = np.asarray(signal, np.float64)
  x = x - x.mean()
  n = len(x)
  if n < 8 or not np.any(x):
    raise ValueError(f"estimate_period needs a varying signal of at least 8 samples, got {n}")
  ac = np.correlate(x, x, mode="full")[n - 1:] / np.arange(n, 0, -1)
  below = np.flatnonzero(ac < 0)
  if below.size == 0:
    raise ValueError("estimate_period: the autocorrelation never crosses zero (no periodicity)")
  start = below[0]
  above = np.flatnonzero(ac[start:] >= 0)
  if above.size == 0:
    raise ValueError("estimate_period: the autocorrelation never rises again (no repeat)")
  up, half = start + above[0], n // 2
  down = np.flatnonzero(ac[up:] < 0)
  stop = up + (down[0] if down.size else len(ac) - up)
  k = up + int(np.argmax(ac[up:stop]))
  if k > half:
    raise ValueError(f"estimate_period: no repeat within half the trace (its peak is at lag "
                     f"{k} of {n} samples): fewer than two cycles, no period")
  if 0 < k < n - 1:
    a, b, c = ac[k - 1], ac[k], ac[k + 1]
    den = a - 2 * b + c
    k = k + (0.5 * (a - c) / den if den != 0 else 0.0)
  return float(k * dt)
