"""Stage 3a, verification of the written model against PyBullet: masses, inertias, joint order,
axes, ranges and torque limits; forward kinematics at random configurations."""
from __future__ import annotations

import mujoco
import numpy as np

from envdesign_jax.robots import get_robot
from tools.build_assets.extract import link_pose, zero_configuration
from tools.build_assets.options import FK_TOL, check, mat_to_quat


def name2id(m, kind, name):
  i = mujoco.mj_name2id(m, kind, name)
  check(i >= 0, f"missing {kind} {name}")
  return i


def verify_static(key, m, pb, bodies, report):
  links = pb["links"]
  total_pb = sum(L["mass"] for L in links.values())
  total_mj = float(m.body_mass.sum())
  check(abs(total_mj - total_pb) <= 1e-3 * total_pb, f"{key}: total mass {total_mj} vs {total_pb}")
  exp = get_robot(key).bullet_mass
  check(abs(total_pb - exp) <= 5e-3 * exp, f"{key}: PyBullet total mass {total_pb} far from {exp}")
  worst_m = worst_i = 0.0
  for B in bodies.values():
    bid = name2id(m, mujoco.mjtObj.mjOBJ_BODY, B["name"])
    dm = abs(m.body_mass[bid] - B["mass"]) / B["mass"]
    di = np.max(np.abs(m.body_inertia[bid] - B["inertia"]) / np.maximum(B["inertia"], 1e-12))
    worst_m, worst_i = max(worst_m, dm), max(worst_i, di)
    check(dm <= 1e-3 and di <= 1e-3, f"{key}/{B['name']}: mass/inertia mismatch "
          f"{m.body_mass[bid]} {m.body_inertia[bid]} vs {B['mass']} {B['inertia']}")
  # joints: order, axes, ranges
  mj_joint_names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt)
                    if m.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE]
  pb_joint_names = [L["joint_name"] for l, L in sorted(links.items())
                    if l >= 0 and L["joint_type"] != 4]
  check(mj_joint_names == pb_joint_names,
        f"{key}: joint order {mj_joint_names} vs {pb_joint_names}")
  act = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, m.actuator_trnid[a, 0])
         for a in range(m.nu)]
  limits = dict(get_robot(key).torque_limits)
  check(act == pb["ordered"], f"{key}: actuator order {act} vs {pb['ordered']}")
  for a, n in enumerate(act):
    check(abs(m.actuator_gear[a, 0] - limits[n]) < 1e-9,
          f"{key}: gear {n} {m.actuator_gear[a, 0]} vs {limits[n]}")
  worst_axis = worst_rng = 0.0
  for l, L in links.items():
    if l < 0 or L["joint_type"] == 4:
      continue
    j = name2id(m, mujoco.mjtObj.mjOBJ_JOINT, L["joint_name"])
    ax = L["axis_world"] / np.linalg.norm(L["axis_world"])
    worst_axis = max(worst_axis, float(np.max(np.abs(m.jnt_axis[j] - ax))))
    if L["lower"] <= L["upper"]:
      check(m.jnt_limited[j], f"{L['joint_name']} not limited")
      worst_rng = max(worst_rng, float(np.max(np.abs(m.jnt_range[j] - [L["lower"], L["upper"]]))))
    else:
      check(not m.jnt_limited[j], f"{L['joint_name']} limited")
  check(worst_axis < 1e-9 and worst_rng < 1e-6, f"{key}: axis {worst_axis} / range {worst_rng}")
  report.update(total_pb=total_pb, total_mj=total_mj, mass_err=worst_m, inertia_err=worst_i,
                axis_err=worst_axis, range_err=worst_rng, nbody=len(bodies))


def set_pybullet_q(p, b, links, q_joint, base_pose):
  for l, L in links.items():
    if l >= 0 and L["joint_type"] != 4:
      p.resetJointState(b, l, q_joint[L["joint_name"]], 0.0)
  if base_pose is not None:
    pos, quat_wxyz = base_pose
    w, x, y, z = quat_wxyz
    p.resetBasePositionAndOrientation(b, pos, [x, y, z, w])


def set_mujoco_q(m, d, q_joint, base_pose):
  d.qpos[:] = m.qpos0
  for n, v in q_joint.items():
    j = name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)
    d.qpos[m.jnt_qposadr[j]] = v
  if base_pose is not None:
    j = name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "root")
    a = m.jnt_qposadr[j]
    d.qpos[a:a + 3] = base_pose[0]
    d.qpos[a + 3:a + 7] = base_pose[1]


def random_q(rng, links, free):
  q = {}
  for l, L in links.items():
    if l < 0 or L["joint_type"] == 4:
      continue
    if L["joint_type"] == 1:
      q[L["joint_name"]] = rng.uniform(-1.0, 1.0)
    elif L["lower"] <= L["upper"]:
      q[L["joint_name"]] = rng.uniform(L["lower"] - 0.3, L["upper"] + 0.3)
    else:
      q[L["joint_name"]] = rng.uniform(-np.pi, np.pi)
  base = None
  if free:
    qu = rng.normal(size=4)
    qu /= np.linalg.norm(qu)
    if qu[0] < 0:
      qu = -qu
    base = (rng.uniform(-1, 1, size=3) + [0, 0, 1.0], qu)
  return q, base


def verify_fk(key, m, env, pb, bodies, report, n_cfg=20, seed=0):
  p, b, links = env._p, pb["body"], pb["links"]
  d = mujoco.MjData(m)
  rng = np.random.default_rng(seed)
  free = -1 in bodies
  slide_dummies = {l for l, L in links.items() if l >= 0 and L["joint_type"] == 1}
  err_pos = err_rot = err_site_xy = err_site_z = err_site_z_slide = 0.0
  for k in range(n_cfg + 1):
    if k == 0:
      q = {L["joint_name"]: 0.0 for l, L in links.items() if l >= 0 and L["joint_type"] != 4}
      base = (links[-1]["com_pos"], mat_to_quat(links[-1]["com_R"])) if free else None
    else:
      q, base = random_q(rng, links, free)
    set_pybullet_q(p, b, links, q, base)
    set_mujoco_q(m, d, q, base)
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    mujoco.mj_camlight(m, d)
    for B in bodies.values():
      bid = name2id(m, mujoco.mjtObj.mjOBJ_BODY, B["name"])
      cpos, cR, _, _ = link_pose(p, b, B["link"])
      err_pos = max(err_pos, float(np.max(np.abs(d.xipos[bid] - cpos))))
      err_rot = max(err_rot, float(np.max(np.abs(d.ximat[bid].reshape(3, 3) - cR))))
    for part in pb["parts"]:
      sid = name2id(m, mujoco.mjtObj.mjOBJ_SITE, "part:" + part["name"])
      if part["floor"]:
        ppos = np.array(p.getBasePositionAndOrientation(pb["floor_ids"][0])[0])
        l = None
      else:
        l = part["link"]
        ppos = link_pose(p, b, l)[0]
      e = np.abs(d.site_xpos[sid] - ppos)
      err_site_xy = max(err_site_xy, float(np.max(e[:2])))
      if l in slide_dummies:
        err_site_z_slide = max(err_site_z_slide, float(e[2]))
      else:
        err_site_z = max(err_site_z, float(e[2]))
  zero_configuration(env)
  check(err_pos < FK_TOL and err_rot < FK_TOL, f"{key}: FK COM err {err_pos}, rot err {err_rot}")
  check(err_site_xy < FK_TOL and err_site_z < FK_TOL,
        f"{key}: part sites err xy {err_site_xy} z {err_site_z}")
  report.update(fk_pos=err_pos, fk_rot=err_rot, site_xy=err_site_xy, site_z=err_site_z,
                site_z_slide=err_site_z_slide)
