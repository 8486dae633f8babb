"""The physics options every asset is built with, the build's error, its number format and the
quaternion convention of the written files."""
from __future__ import annotations

import numpy as np

from envdesign_jax.parity.convert import mat_to_quat_wxyz

TIMESTEP = 0.0165 / 4  # scene_stadium: timestep 0.0165/4, frame_skip 4
FRAME_SKIP = 4
GRAVITY = 9.8
FLOOR_LATERAL_FRICTION = 0.8  # scene_stadium: changeDynamics(floor, lateralFriction=0.8)
CONTACT_SOLREF = (0.01, 1.0)  # timeconst ~2.4 timesteps, critically damped
CONTACT_SOLIMP = (0.9, 0.95, 0.001, 0.5, 2.0)  # MuJoCo default impedance curve
# Joint limits: Bullet's multibody limit constraint only stops motion further out of range (no
# position correction: a joint that starts outside its range, like the Ant's ankles at 0, stays
# there unless pushed back). MuJoCo's "direct" solref (-stiffness, -damping) with stiffness 0
# gives the same velocity-level limit; damping ~ 2/(dmax*0.01) as a 0.01 s timeconst would.
LIMIT_SOLREF = (0.0, -200.0)
# near-hard impedance: with zero stiffness a soft limit would creep under a steady load at
# (1-d)/d x the unconstrained acceleration / damping; d = 0.999 keeps that creep negligible.
LIMIT_SOLIMP = (0.99, 0.999, 0.001, 0.5, 2.0)
FK_TOL = 1e-5   # m / rad: forward kinematics, MuJoCo vs PyBullet


class BuildError(RuntimeError):
  pass


def check(cond, msg):
  if not cond:
    raise BuildError(msg)


def mat_to_quat(R):
  """MuJoCo's quaternion (w, x, y, z) of rotation R, with w >= 0."""
  q = mat_to_quat_wxyz(np.ascontiguousarray(R, dtype=float))
  return -q if q[0] < 0 else q


def fmt(v, prec=12):
  v = np.atleast_1d(np.asarray(v, dtype=float))
  out = []
  for x in v:
    if abs(x) < 1e-9:
      x = 0.0
    out.append(f"{x:.{prec}g}")
  return " ".join(out)
