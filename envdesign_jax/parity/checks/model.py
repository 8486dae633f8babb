"""Check 1, the model: masses, inertias, COMs, joints, torque limits, feet, dt, gravity.

Every body with mass (PyBullet ``getDynamicsInfo`` of the base and links, the MuJoCo body of the
same name) and every joint, at q = 0, against the MuJoCo model the port loads.
"""
from __future__ import annotations

import mujoco
import numpy as np

from envdesign_jax.parity import bridge as O
from envdesign_jax.parity import tolerances as T
from envdesign_jax.parity.bridge import bullet_torque_limits
from envdesign_jax.parity.convert import quat_xyzw_to_mat
from envdesign_jax.parity.port import get_port
from envdesign_jax.parity.rows import row, short


def check_model(robot, env=None):
  """Rows of check 1 for ``robot`` (``env``: its loaded original, else one is loaded)."""
  pr = get_port(robot)
  mj = pr.mj
  env = env or O.load_original(robot)
  p, r = env._p, env.robot
  b = r.objects[0]
  rows = []
  O.set_state(env, O.zero_state(env), bookkeeping=False)
  qpos0 = np.array(mj.qpos0)
  d = mujoco.MjData(mj)
  d.qpos[:] = qpos0
  mujoco.mj_forward(mj, d)
  # masses and inertia tensors (world frame, at the zero configuration), body by body
  links = [(-1, p.getBodyInfo(b)[0].decode())] + [
      (j, p.getJointInfo(b, j)[12].decode()) for j in range(p.getNumJoints(b))]
  worst_m = worst_i = worst_c = 0.0
  tot_b = tot_m = 0.0
  nb = 0
  for li, name in links:
    dyn = p.getDynamicsInfo(b, li)
    mass = dyn[0]
    if mass == 0:
      continue
    bid = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, name)
    if bid < 0:
      rows.append(row("1 model", f"body {name}", f"{mass:.4g} kg", "missing", 1.0, T.MODEL_REL))
      continue
    nb += 1
    if li == -1:
      pos, orn = p.getBasePositionAndOrientation(b)
    else:
      pos, orn = p.getLinkState(b, li, computeForwardKinematics=1)[:2]
    rb = quat_xyzw_to_mat(orn)
    ib = rb @ np.diag(dyn[2]) @ rb.T
    rm = d.ximat[bid].reshape(3, 3)
    im = rm @ np.diag(mj.body_inertia[bid]) @ rm.T
    worst_m = max(worst_m, abs(mj.body_mass[bid] - mass) / mass)
    worst_i = max(worst_i, np.abs(ib - im).max() / np.abs(ib).max())
    worst_c = max(worst_c, np.abs(np.array(pos) - d.xipos[bid]).max())
    tot_b += mass
    tot_m += mj.body_mass[bid]
  rows.append(row("1 model", f"total mass ({nb} bodies)", f"{tot_b:.4f}", f"{tot_m:.4f}",
                   abs(tot_m - tot_b) / tot_b, T.MODEL_REL))
  rows.append(row("1 model", "body mass, worst rel err", "", "", worst_m, T.MODEL_REL))
  rows.append(row("1 model", "inertia tensor (world), worst rel err", "", "", worst_i, T.MODEL_REL))
  rows.append(row("1 model", "COM position at q=0, worst abs err (m)", "", "", worst_c,
                  T.MODEL_REL))
  # joints: order, axes (world, q=0), anchors, ranges, torque limits
  act_names_b = [j.joint_name for j in r.ordered_joints]
  jnt = mj.actuator_trnid[:, 0]
  act_names_m = [mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_JOINT, int(j)) for j in jnt]
  rows.append(row("1 model", "actuated joint order", ",".join(act_names_b)[:40] + "...",
                   "same" if act_names_b == act_names_m else ",".join(act_names_m)[:40],
                   0.0 if act_names_b == act_names_m else 1.0, T.EXACT))
  lay = O.layout(env)
  worst_ax = worst_anchor = worst_rng = 0.0
  for j, name in zip(lay.joints, lay.names):
    info = p.getJointInfo(b, j)
    jid = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, name)
    if jid < 0:
      rows.append(row("1 model", f"joint {name}", "present", "missing", 1.0, T.EXACT))
      continue
    ls = p.getLinkState(b, j, computeForwardKinematics=1)
    axis_w = quat_xyzw_to_mat(ls[5]) @ np.array(info[13])
    axis_w /= np.linalg.norm(axis_w)
    worst_ax = max(worst_ax, np.abs(axis_w - d.xaxis[jid]).max())
    worst_anchor = max(worst_anchor, np.abs(np.array(ls[4]) - d.xanchor[jid]).max())
    if info[8] <= info[9]:   # limited in Bullet
      worst_rng = max(worst_rng, np.abs(np.array(info[8:10]) - mj.jnt_range[jid]).max() /
                      (info[9] - info[8]))
  rows.append(row("1 model", "joint axes (world, q=0), worst abs err", "", "", worst_ax,
                  T.MODEL_REL))
  norms = {n: np.linalg.norm(p.getJointInfo(b, j)[13]) for j, n in zip(lay.joints, lay.names)}
  odd = {n: v for n, v in norms.items() if abs(v - 1.0) > 1e-6}
  rows.append(row("1 model", "joint axis norms |u| (Bullet dynamics uses u unnormalized, note F)",
                   ", ".join(f"{n} {v:.3f}" for n, v in odd.items())[:60] or "all 1", "all 1",
                   max([abs(v - 1.0) for v in norms.values()], default=0.0), None))
  rows.append(row("1 model", "joint anchors (world, q=0), worst err (m)", "", "", worst_anchor,
                   T.MODEL_REL))
  rows.append(row("1 model", "joint ranges, worst err / range", "", "", worst_rng, T.MODEL_REL))
  tb = np.array(bullet_torque_limits(env))
  tm = mj.actuator_gear[:, 0] * pr.params.torque_scale
  rows.append(row("1 model", "torque limits (N m)", short(tb), short(tm),
                   np.abs(tb - tm).max() / tb.max(), T.MODEL_REL))
  feet_ok = list(r.foot_list) == list(pr.env.spec.feet)
  rows.append(row("1 model", "feet", ",".join(r.foot_list)[:40], "same" if feet_ok else
                   ",".join(pr.env.spec.feet), 0.0 if feet_ok else 1.0, T.EXACT))
  dt_b, dt_m = env.scene.dt, pr.env.control_dt
  rows.append(row("1 model", "control dt (s)", f"{dt_b:.6g}", f"{dt_m:.6g}",
                   abs(dt_b - dt_m) / dt_b, T.MODEL_REL))
  h_b, h_m = env.scene.timestep, float(mj.opt.timestep)
  rows.append(row("1 model", "physics timestep (s)", f"{h_b:.6g}", f"{h_m:.6g}",
                   abs(h_b - h_m) / h_b, T.MODEL_REL))
  g_m = -float(mj.opt.gravity[2])
  rows.append(row("1 model", "gravity", "9.8", f"{g_m:.4g}", abs(g_m - 9.8) / 9.8, T.MODEL_REL))
  return rows
