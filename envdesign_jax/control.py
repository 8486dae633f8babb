"""From the agent's action to joint torques, and Bullet's per-link damping, per physics substep."""
from __future__ import annotations

import jax.numpy as jnp

# btMultiBody's default linear and angular damping; Bullet applies
# -m v (k + k|v|) and -I w (k + k|w|) to every link's centre of mass, each substep.
BULLET_LINK_DAMPING = 0.04


def torque_ctrl(action, torque_scale):
  """MuJoCo ``ctrl`` for the torque mapping power * power_coef * clip(a, -1, 1) * torque_scale.

  The motors' ``gear`` holds power * power_coef (the torque limit), so ctrl is the clipped action.
  """
  return jnp.clip(action, -1.0, 1.0) * torque_scale


def link_damping_xfrc(cvel, subtree_com_root, xipos, ximat, mass, inertia,
                      k: float = BULLET_LINK_DAMPING):
  """Bullet's link damping as MuJoCo ``xfrc_applied`` rows [force(3), torque(3)] per body.

  cvel [nbody, 6] (angular; linear at subtree_com_root), xipos [nbody, 3], ximat [nbody, 3, 3]
  (inertial frames), mass [nbody], inertia [nbody, 3] (principal, in the inertial frame).
  """
  w = cvel[:, :3]
  v = cvel[:, 3:] + jnp.cross(w, xipos - subtree_com_root)
  vnorm = jnp.linalg.norm(v, axis=-1, keepdims=True)
  force = -mass[:, None] * v * (k + k * vnorm)
  w_local = jnp.einsum("bji,bj->bi", ximat, w)
  wnorm = jnp.linalg.norm(w, axis=-1, keepdims=True)
  torque_local = -inertia * w_local * (k + k * wnorm)
  torque = jnp.einsum("bij,bj->bi", ximat, torque_local)
  return jnp.concatenate([force, torque], axis=-1)


def pd_target(action, lo, hi):
  """The PD target angle: the actor's [-1, 1] output mapped linearly onto the joint's range."""
  return lo + 0.5 * (jnp.clip(action, -1.0, 1.0) + 1.0) * (hi - lo)


def pd_torque_fraction(target, q, qdot, kp, kd, torque_scale):
  """PD torque as a fraction of each joint's torque limit: kp (target - q) - kd qdot, clipped
  to +-torque_scale (the scaled limit). Multiply by the limit (the motor gear) for N m."""
  return jnp.clip(kp * (target - q) - kd * qdot, -torque_scale, torque_scale)
