"""One env step of physics: ``substeps`` mjx.steps under torque or PD control, with Bullet's link
damping and its unnormalised joint axes reproduced.

Axis norm: Bullet's dynamics use a joint's MJCF axis u unnormalised while its kinematics rotate by
q about u/|u| (Ant ankles |u| = sqrt 2, Humanoid arms). Such a joint moves as if its inertia were
|u|^2 larger. MuJoCo's joint velocity here is v = |u| qd (the link's true angular rate in Bullet's
dynamics), the torque on it tau/|u|, and after each substep the angle is pulled back so that it
advances by h v / |u| = h qd, as Bullet's does (PARITY.md, note F).
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

from envdesign_jax import control, observation, reward
from envdesign_jax.env.model import Model


def substeps(model: Model, n: int, d, ctrl_fn):
  """``n`` mjx.steps; ``ctrl_fn(d) -> (ctrl, out)`` sets each substep's motors. Each substep also
  applies Bullet's link damping and the axis-norm correction. Returns (data as the last mjx.step
  leaves it, the stacked outs)."""
  m = model
  mass, inertia = jnp.asarray(m.body_mass), jnp.asarray(m.body_inertia)
  odd = np.flatnonzero(np.abs(m.act_axis_norm - 1.0) > 1e-9)
  odd_q, odd_v, odd_k = m.act_qpos[odd], m.act_dof[odd], 1.0 - 1.0 / m.act_axis_norm[odd]

  def substep(d, _):
    ctrl, out = ctrl_fn(d)
    xfrc = control.link_damping_xfrc(d.cvel, d.subtree_com[m.body_root], d.xipos, d.ximat,
                                     mass, inertia)
    d = mjx.step(m.mx, d.replace(ctrl=ctrl, xfrc_applied=xfrc))
    if odd.size:
      d = d.replace(qpos=d.qpos.at[odd_q].add(-m.dt * d.qvel[odd_v] * odd_k))
    return d, out

  return jax.lax.scan(substep, d, None, length=n)


def torque_physics(model: Model, n: int, params, d, action):
  """Torque control: the torque power * power_coef * clip(a) * torque_scale held over ``n``
  mjx.steps. Returns the data as the last mjx.step leaves it."""
  ctrl = control.torque_ctrl(action, params.torque_scale) / model.act_axis_norm
  d, _ = substeps(model, n, d, lambda d: (ctrl, None))
  return d


def pd_physics(model: Model, n: int, cost_scale: float, params, d, action):
  """PD control: ``n`` mjx.steps, the torque recomputed at every substep from that substep's q and
  qdot. Returns (data as the last mjx.step leaves it, electricity cost, joints-at-limit cost), the
  costs averaged over the substeps with the torque fraction tau/L in place of the action: the
  same scale as torque control, where the action is tau/L."""
  m = model
  target = control.pd_target(action, m.act_lo, m.act_hi)

  def ctrl_fn(d):
    q, qdot = d.qpos[m.act_qpos], d.qvel[m.act_dof] / m.act_axis_norm
    frac = control.pd_torque_fraction(target, q, qdot, params.pd_kp, params.pd_kd,
                                      params.torque_scale)
    _, pos_scaled, speed = observation.joint_features(q, qdot, m.act_lo, m.act_hi)
    costs = jnp.stack([reward.electricity(frac, speed, cost_scale),
                       reward.joints_at_limit(pos_scaled)])
    return frac / m.act_axis_norm, costs

  d, costs = substeps(model, n, d, ctrl_fn)
  costs = jnp.mean(costs, axis=0)
  return d, costs[0], costs[1]
