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
SOLVER_ITERATIONS = 1   # Newton iterations (ls_iterations 4)
# Per-robot calibration of the contact solver against the original's contact statistics (issue 11,
# PARITY.md note G): HalfCheetah is the one robot whose reward reads six links' floor contacts
# (alive = -1 while a shin or thigh is flagged). With the defaults its feet are flagged 0.07-0.09
# of the steps less often than Bullet's under random actions (the feet leave the floor more
# often); two Newton iterations and a slightly underdamped contact (damping ratio 0.85) bring
# every link's fraction and alive per step within 0.03 of Bullet's (mean over three episode
# seeds of about 100 episodes, each engine; the grid that chose it is in PARITY.md note G).
# The Humanoid (17 motors, 66 self-collision pairs, near-hard joint limits) needs three Newton
# iterations to stay bounded under saturated actions (PARITY.md note I): with one, a held
# +-1 action sends some episodes' joints to 1e3-1e10 rad/s within a few steps (rewards down to
# -1e14; Bullet's stay under 100 rad/s and -26 per step), with two one step in 12800 still does.
ROBOT_SOLVER = {
    "halfcheetah": {"iterations": 2, "solref": (0.01, 0.85),
                    "why": "bring the\nrandom-policy contact fractions of its links within 0.03"
                           " of Bullet's (PARITY.md note G)"},
    "humanoid": {"iterations": 3,
                 "why": "keep its joint\nspeeds bounded under saturated actions, as Bullet's"
                        " are (PARITY.md note I)"},
}


def solver_options(key: str) -> tuple[int, tuple[float, float]]:
  """(Newton iterations, contact solref) of robot ``key``."""
  o = ROBOT_SOLVER.get(key, {})
  return o.get("iterations", SOLVER_ITERATIONS), o.get("solref", CONTACT_SOLREF)


def solver_reason(key: str) -> str:
  """Why robot ``key``'s solver options differ from the defaults ('' where they do not); its
  line breaks are the asset comment's."""
  return ROBOT_SOLVER.get(key, {}).get("why", "")


# Joint limits: Bullet's multibody limit constraint only stops motion further out of range (no
# position correction: a joint that starts outside its range, like the Ant's ankles at 0, stays
# there unless pushed back). MuJoCo's "direct" solref (-stiffness, -damping) with stiffness 0
# gives the same velocity-level limit; damping ~ 2/(dmax*0.01) as a 0.01 s timeconst would.
LIMIT_SOLREF = (0.0, -200.0)
# near-hard impedance: with zero stiffness a soft limit would creep under a steady load at
# (1-d)/d x the unconstrained acceleration / damping; d = 0.999 keeps that creep negligible.
LIMIT_SOLIMP = (0.99, 0.999, 0.001, 0.5, 2.0)
FK_TOL = 1e-5   # m / rad: forward kinematics, MuJoCo vs PyBullet
# Foot contact flags (issue 11). The originals flag a foot while Bullet keeps a contact manifold
# point between it and the floor (robot_bases.BodyPart.contact_list = getContactPoints). Bullet adds
# a point below, and drops it above, the manifold's contact breaking threshold, which with the
# dispatcher's default CD_USE_RELATIVE_CONTACT_BREAKING_THRESHOLD is
#   btCollisionShape::getContactBreakingThreshold(gContactBreakingThreshold)
#     = gContactBreakingThreshold x getAngularMotionDisc()
#     = 0.02 x (|AABB centre| + |AABB half-extent|)      (link-local AABB, COM frame)
# of the link's compound shape (the floor's plane is unbounded: the link's value is the minimum).
# The local AABB depends on how PyBullet's MJCF importer built the geom (measured, every foot to
# 0.1 mm, by tools/measure_contact_flags.py):
#   - fromto capsules (Hopper, Walker2D, Ant): the exact capsule bounds plus Bullet's default
#     convex margin 0.04 on every half-extent;
#   - pos/size capsules (HalfCheetah): btCapsuleShape's AABB, the box (r, r, r + halflength)
#     rotated into the link frame (|R| (r, r, r+hl)), no extra margin;
#   - spheres (Humanoid feet): the radius, no extra margin.
BULLET_BREAKING_THRESHOLD = 0.02
BULLET_CONVEX_MARGIN = 0.04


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
