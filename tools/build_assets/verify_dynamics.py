"""Stage 3b, verification of contacts and dynamics: which link pairs touch at random configurations
(self and floor), resting height after 2 s of zero action, 200 finite MJX steps."""
from __future__ import annotations

import io
from contextlib import redirect_stdout

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from tools.build_assets.collisions import body_name
from tools.build_assets.extract import zero_configuration
from tools.build_assets.options import FRAME_SKIP, TIMESTEP, check
from tools.build_assets.verify_model import name2id, random_q, set_mujoco_q, set_pybullet_q


def clear_manifolds(p, b, links, free):
  """Move the robot far away and run collision detection, so that no contact manifold from
    the previous configuration survives (Bullet keeps persistent manifolds between calls)."""
  if free:
    p.resetBasePositionAndOrientation(b, [0, 0, 100], [0, 0, 0, 1])
  for l, L in links.items():
    if l >= 0 and L["joint_type"] != 4:
      v = 100.0 if (L["joint_type"] == 1 and abs(L["axis_world"][2]) > 0.5) else 0.0
      p.resetJointState(b, l, v, 0.0)
  # spread the limbs: self pairs overlapping at 0 stay overlapping, so also separate by
  # pulling every hinge to +pi/2 then -pi/2 (two passes)
  p.performCollisionDetection()
  for v in (1.5, -1.5):
    for l, L in links.items():
      if l >= 0 and L["joint_type"] == 0:
        p.resetJointState(b, l, v, 0.0)
    p.performCollisionDetection()


def verify_contacts(key, m, env, pb, bodies, report, n_cfg=300, seed=1, depth=0.01):
  """Which link pairs are in contact (penetration deeper than `depth`) at random configurations:
    self contacts and floor contacts must be the same sets in both engines."""
  p, b, links = env._p, pb["body"], pb["links"]
  d = mujoco.MjData(m)
  rng = np.random.default_rng(seed)
  free = -1 in bodies
  lname = {l: links[l]["name"] for l in links}
  floor_id = pb["floor_ids"][0]
  mismatches = 0
  seen = set()
  err_floor = err_self = 0.0
  for k in range(n_cfg):
    q, base = random_q(rng, links, free)
    q = {n: rng.uniform(-3, 3) if not n.startswith("ignore") else v for n, v in q.items()}
    if not free:  # planar robots: lower the root far enough to hit the floor
      for l, L in links.items():
        if l >= 0 and L["joint_type"] == 1 and abs(L["axis_world"][2]) > 0.5:
          q[L["joint_name"]] = rng.uniform(-1.2, 0.2)
    else:
      base = (np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0.0, 1.0)]), base[1])
    clear_manifolds(p, b, links, free)
    set_pybullet_q(p, b, links, q, base)
    p.performCollisionDetection()
    pbs = {}
    for c in p.getContactPoints(b, b) + p.getContactPoints(b, floor_id):
      if c[2] == b and c[1] == b:
        key2 = tuple(sorted((lname[c[3]], lname[c[4]])))
      else:
        key2 = ("floor", lname[c[3]])
      pbs[key2] = min(pbs.get(key2, 0.0), c[8])
    set_mujoco_q(m, d, q, base)
    mujoco.mj_fwdPosition(m, d)
    mjs = {}
    for i in range(d.ncon):
      c = d.contact[i]
      b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
      n1 = body_name(m, b1) if b1 else "floor"
      n2 = body_name(m, b2) if b2 else "floor"
      key2 = (("floor", n2 if n1 == "floor" else n1) if "floor" in (n1, n2)
              else tuple(sorted((n1, n2))))
      mjs[key2] = min(mjs.get(key2, 0.0), c.dist)
    deep_pb = {k2 for k2, v in pbs.items() if v < -depth}
    deep_mj = {k2 for k2, v in mjs.items() if v < -depth}
    seen |= deep_pb
    for k2 in set(pbs) & set(mjs):
      if pbs[k2] < -1e-3 and mjs[k2] < -1e-3:
        e = abs(pbs[k2] - mjs[k2])
        if k2[0] == "floor":
          err_floor = max(err_floor, e)
        else:
          err_self = max(err_self, e)
    # a pair deep in one engine must at least touch in the other
    # (penetration depths of self pairs can differ: Bullet's GJK/EPA on compound children is
    # approximate, MuJoCo's capsule/sphere tests are analytic; floor depths are compared below)
    bad = [k2 for k2 in deep_pb if k2 not in mjs or mjs[k2] >= 0] + \
       [k2 for k2 in deep_mj if k2 not in pbs or pbs[k2] >= 0]
    if bad:
      mismatches += 1
      if mismatches <= 3:
        print(f"  contact mismatch {key} cfg {k}: {bad} pb={pbs} mj={mjs}")
  zero_configuration(env)
  check(mismatches == 0, f"{key}: contact sets differ in {mismatches} configurations")
  check(err_floor < 1e-3, f"{key}: floor penetration depth differs by {err_floor}")
  report.update(contact_cfgs=n_cfg, contact_pairs_seen=len(seen), depth_floor=err_floor,
                depth_self=err_self)


def resting_height(key, m, env, pb, bodies, seconds=2.0):
  n_env = int(round(seconds / (TIMESTEP * FRAME_SKIP)))
  # PyBullet: the env itself, joints set to exactly 0 after reset, zero action
  with redirect_stdout(io.StringIO()):
    env.reset()
  zero_configuration(env)
  a = np.zeros(env.action_space.shape)
  for _ in range(n_env):
    env.step(a)
  z_pb = float(env.robot.robot_body.current_position()[2])
  d = mujoco.MjData(m)
  mujoco.mj_resetData(m, d)
  for _ in range(n_env * FRAME_SKIP):
    mujoco.mj_step(m, d)
  tid = name2id(m, mujoco.mjtObj.mjOBJ_BODY, "torso")
  z_mj = float(d.xipos[tid][2])
  check(np.all(np.isfinite(d.qpos)), f"{key}: MuJoCo state not finite")
  return z_pb, z_mj


def verify_mjx(path, n=200):
  m = mujoco.MjModel.from_xml_path(path)
  mx = mjx.put_model(m)
  dx = mjx.put_data(m, mujoco.MjData(m))
  step = jax.jit(mjx.step)
  for _ in range(n):
    dx = step(mx, dx)
  ok = bool(jnp.all(jnp.isfinite(dx.qpos)) & jnp.all(jnp.isfinite(dx.qvel)))
  check(ok, f"{path}: MJX state not finite after {n} steps")
  d = mujoco.MjData(m)
  for _ in range(n):
    mujoco.mj_step(m, d)
  tid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "torso")
  return (float(dx.xipos[tid][2]), float(d.xipos[tid][2]),
          float(np.max(np.abs(np.asarray(dx.qpos) - d.qpos))))
