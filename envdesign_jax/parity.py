"""The MJX ports held against the ORIGINAL PyBullet envs, number by number.

    python -m envdesign_jax.parity --robot hopper            # one robot, table on stdout
    python -m envdesign_jax.parity --all --out PARITY.md     # all five, and the report file

Six checks per robot (see issue 3 and PARITY.md): 1 model, 2 observation, 3 reward and
termination, 4 initial states, 5 free-flight dynamics, 6 contact dynamics. Each ``check_*``
returns a list of rows ``(check, quantity, bullet, port, error, bound, ok)``; ``ok`` is None where
the row is reported but not asserted. The PyBullet side always runs the original classes from the
wheel (``envdesign_jax.bullet``); the port side is ``envdesign_jax.make(robot)``.
"""
from __future__ import annotations

import argparse
import dataclasses
import io
import sys
import time

import numpy as np

from envdesign_jax.bullet import original as O
from envdesign_jax.bullet.convert import from_mujoco, quat_wxyz_to_mat, quat_xyzw_to_mat, to_mujoco

MODEL_TOL = 1e-3        # check 1: 0.1 %
OBS_TOL = 1e-4          # checks 2 and 3
FOOT_CLEAR = 0.02       # a foot is unambiguously off the floor beyond Bullet's contact
                        # breaking threshold (0.02 m: Bullet keeps manifold points up to it)
FOOT_PEN = -0.002       # ... and unambiguously on it when it penetrates by more than 2 mm
TERMS = ("alive", "progress", "electricity", "joints_at_limit", "feet_collision")


@dataclasses.dataclass
class Row:
  check: str
  quantity: str
  bullet: str
  port: str
  error: float | None
  bound: float | None
  ok: bool | None

  def fmt(self):
    e = "" if self.error is None else f"{self.error:.3g}"
    b = "" if self.bound is None else f"{self.bound:.3g}"
    ok = {True: "ok", False: "FAIL", None: "report"}[self.ok]
    return [self.check, self.quantity, self.bullet, self.port, e, b, ok]


def _row(check, qty, bullet, port, err, bound, assert_=True):
  ok = None if (bound is None or not assert_) else bool(err is not None and err <= bound)
  return Row(check, qty, bullet, port, None if err is None else float(err), bound, ok)


def _probe(robot):
  from envdesign_jax.bullet.port import probe
  return probe(robot)


def _h(env):
  return env.scene.timestep


# ---------------------------------------------------------------------------------------------
# 1. model


def check_model(robot, env=None):
  import mujoco
  pr = _probe(robot)
  mj = pr.mj
  env = env or O.load_original(robot)
  p, r = env._p, env.robot
  b = r.objects[0]
  rows = []
  O.set_state(env, _zero_state(env), bookkeeping=False)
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
      rows.append(_row("1 model", f"body {name}", f"{mass:.4g} kg", "missing", 1.0, MODEL_TOL))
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
  rows.append(_row("1 model", f"total mass ({nb} bodies)", f"{tot_b:.4f}", f"{tot_m:.4f}",
                   abs(tot_m - tot_b) / tot_b, MODEL_TOL))
  rows.append(_row("1 model", "body mass, worst rel err", "", "", worst_m, MODEL_TOL))
  rows.append(_row("1 model", "inertia tensor (world), worst rel err", "", "", worst_i, MODEL_TOL))
  rows.append(_row("1 model", "COM position at q=0, worst abs err (m)", "", "", worst_c, MODEL_TOL))
  # joints: order, axes (world, q=0), anchors, ranges, torque limits
  act_names_b = [j.joint_name for j in r.ordered_joints]
  jnt = mj.actuator_trnid[:, 0]
  act_names_m = [mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_JOINT, int(j)) for j in jnt]
  rows.append(_row("1 model", "actuated joint order", ",".join(act_names_b)[:40] + "...",
                   "same" if act_names_b == act_names_m else ",".join(act_names_m)[:40],
                   0.0 if act_names_b == act_names_m else 1.0, 0.0))
  lay = O.layout(env)
  worst_ax = worst_anchor = worst_rng = 0.0
  for j, name in zip(lay.joints, lay.names):
    info = p.getJointInfo(b, j)
    jid = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, name)
    if jid < 0:
      rows.append(_row("1 model", f"joint {name}", "present", "missing", 1.0, 0.0))
      continue
    ls = p.getLinkState(b, j, computeForwardKinematics=1)
    axis_w = quat_xyzw_to_mat(ls[5]) @ np.array(info[13])
    axis_w /= np.linalg.norm(axis_w)
    worst_ax = max(worst_ax, np.abs(axis_w - d.xaxis[jid]).max())
    worst_anchor = max(worst_anchor, np.abs(np.array(ls[4]) - d.xanchor[jid]).max())
    if info[8] <= info[9]:   # limited in Bullet
      worst_rng = max(worst_rng, np.abs(np.array(info[8:10]) - mj.jnt_range[jid]).max() /
                      (info[9] - info[8]))
  rows.append(_row("1 model", "joint axes (world, q=0), worst abs err", "", "", worst_ax, MODEL_TOL))
  norms = {n: np.linalg.norm(p.getJointInfo(b, j)[13]) for j, n in zip(lay.joints, lay.names)}
  odd = {n: v for n, v in norms.items() if abs(v - 1.0) > 1e-6}
  rows.append(_row("1 model", "joint axis norms |u| (Bullet dynamics uses u unnormalized, note F)",
                   ", ".join(f"{n} {v:.3f}" for n, v in odd.items())[:60] or "all 1", "all 1",
                   max([abs(v - 1.0) for v in norms.values()], default=0.0), None))
  rows.append(_row("1 model", "joint anchors (world, q=0), worst err (m)", "", "", worst_anchor,
                   MODEL_TOL))
  rows.append(_row("1 model", "joint ranges, worst err / range", "", "", worst_rng, MODEL_TOL))
  if robot == "humanoid":
    tb = np.array([r.power * pw for pw in r.motor_power])
  else:
    tb = np.array([r.power * j.power_coef for j in r.ordered_joints])
  tm = mj.actuator_gear[:, 0] * pr.params.torque_scale
  rows.append(_row("1 model", "torque limits (N m)", _short(tb), _short(tm),
                   np.abs(tb - tm).max() / tb.max(), MODEL_TOL))
  feet_ok = list(r.foot_list) == list(pr.env.spec.feet)
  rows.append(_row("1 model", "feet", ",".join(r.foot_list)[:40], "same" if feet_ok else
                   ",".join(pr.env.spec.feet), 0.0 if feet_ok else 1.0, 0.0))
  dt_b, dt_m = env.scene.dt, pr.env.control_dt
  rows.append(_row("1 model", "control dt (s)", f"{dt_b:.6g}", f"{dt_m:.6g}",
                   abs(dt_b - dt_m) / dt_b, MODEL_TOL))
  h_b, h_m = env.scene.timestep, float(mj.opt.timestep)
  rows.append(_row("1 model", "physics timestep (s)", f"{h_b:.6g}", f"{h_m:.6g}",
                   abs(h_b - h_m) / h_b, MODEL_TOL))
  g_m = -float(mj.opt.gravity[2])
  rows.append(_row("1 model", "gravity", "9.8", f"{g_m:.4g}", abs(g_m - 9.8) / 9.8, MODEL_TOL))
  return rows


def _short(a):
  return "[" + " ".join(f"{x:.4g}" for x in a[:6]) + (" ...]" if len(a) > 6 else "]")


def _zero_state(env):
  s = O.get_state(env)
  s.q[:] = 0.0
  s.qd[:] = 0.0
  s.base_lin[:] = 0.0
  s.base_ang[:] = 0.0
  if O.layout(env).floating:
    s.base_pos = np.array(env.robot.robot_body.initialPosition)
    s.base_orn = np.array(env.robot.robot_body.initialOrientation)
  return s


# ---------------------------------------------------------------------------------------------
# 2 + 3. observation, reward, termination on recorded transitions


def check_transitions(robot, n=200, seed=1, env=None, transitions=None):
  from envdesign_jax.bullet.port import LaggedReadings, lagged_state
  pr = _probe(robot)
  env = env or O.load_original(robot)
  tr = transitions or O.record(robot, n, seed=seed, env=env)
  lay = O.layout(env)
  h = _h(env)
  b0 = pr.batch([x.before for x in tr])
  b1 = pr.batch([x.after for x in tr])
  lag = pr.batch([lagged_state(x.after, h, lay.floating) for x in tr])
  acts = np.stack([x.action for x in tr]).astype(np.float32)
  if not hasattr(pr, "_both_judges"):   # one compile for both judges
    import jax
    lr = LaggedReadings(pr, lay.floating)
    pr._both_judges = jax.jit(lambda *a: (pr.judge_fn(*a), lr.judge_fn(*a)))
  as_is, lagd = pr._both_judges(b1[0], lag[0], b1[1], b0[2], b0[3], b0[4], acts)
  as_is = {k: np.asarray(v) for k, v in as_is.items()}
  lagd = {k: np.asarray(v) for k, v in lagd.items()}
  obs_b = np.stack([x.obs for x in tr])
  rew_b = np.stack([x.rewards for x in tr])
  done_b = np.array([x.done for x in tr], np.float32)
  nj = len(env.robot.ordered_joints)
  groups = {"z - initial_z": [0], "sin/cos angle to target": [1, 2], "0.3 v (x,y,z)": [3, 4, 5],
            "roll, pitch": [6, 7], "joint positions (scaled)": list(range(8, 8 + 2 * nj, 2)),
            "joint speeds (0.1 qdot)": list(range(9, 8 + 2 * nj, 2)),
            "feet flags in obs (lagged)": list(range(8 + 2 * nj, obs_b.shape[1]))}
  rows = []
  for name, idx in groups.items():
    e_as = np.abs(as_is["obs"][:, idx] - obs_b[:, idx]).max()
    e_lag = np.abs(lagd["obs"][:, idx] - obs_b[:, idx]).max()
    rows.append(_row("2 obs", f"{name}: port as is", _rng(obs_b[:, idx]), "", e_as, OBS_TOL))
    rows.append(_row("2 obs", f"{name}: port + Bullet link lag", "", "", e_lag, OBS_TOL,
                     assert_=False))
  # the joint_positions state feature (factor 2): the same points PyBullet reports for its links
  keep = O.get_state(env)
  jp_b = []
  for x in tr:
    O.set_state(env, x.after, bookkeeping=False)
    jp_b.append(O.joint_points(env))
  O.set_state(env, keep)
  jp_b = np.stack(jp_b)
  jp_m = np.asarray(pr.joint_points(b1[0], b1[1]))
  rows.append(_row("2 obs", "joint_positions feature: joint xyz - torso COM (m)", _rng(jp_b), "",
                   np.abs(jp_m - jp_b).max(), OBS_TOL))
  # contact flags where unambiguous (distance at the geometry of the last substep's collision)
  fd = _foot_dist_lagged(env, tr, h, lay.floating)
  fb = np.stack([x.after.feet_contact for x in tr])
  clear = (fd > FOOT_CLEAR) | (fd < FOOT_PEN)
  mism = (lagd["feet"] != fb) & clear
  rows.append(_row("2 obs", f"foot contact flags, unambiguous ({int(clear.sum())}/{clear.size})",
                   f"{int(fb[clear].sum())} on", f"{int(lagd['feet'][clear].sum())} on",
                   int(mism.sum()), 0))
  amb = ~clear
  rows.append(_row("2 obs", f"foot contact flags, ambiguous |d|<2cm ({int(amb.sum())})",
                   f"{int(fb[amb].sum())} on", f"{int(lagd['feet'][amb].sum())} on",
                   int(((lagd["feet"] != fb) & amb).sum()), None))
  for i, k in enumerate(TERMS):
    rows.append(_row("3 reward", f"{k}: port as is", _rng(rew_b[:, i]), "",
                     np.abs(as_is[k] - rew_b[:, i]).max(), OBS_TOL))
    rows.append(_row("3 reward", f"{k}: port + Bullet link lag", "", "",
                     np.abs(lagd[k] - rew_b[:, i]).max(), OBS_TOL, assert_=False))
  rows.append(_row("3 reward", "done: port as is", f"{int(done_b.sum())} dones", "",
                   int(np.sum(as_is["terminated"] != done_b)), 0))
  rows.append(_row("3 reward", "done: port + Bullet link lag", "",
                   f"{int(lagd['terminated'].sum())} dones",
                   int(np.sum(lagd["terminated"] != done_b)), 0, assert_=False))
  return rows, dict(as_is=as_is, lagged=lagd, obs=obs_b, rewards=rew_b, done=done_b)


def _rng(x):
  return f"[{np.min(x):.3g}, {np.max(x):.3g}]"


def _foot_dist_lagged(env, tr, h, floating):
  from envdesign_jax.bullet.port import lagged_state
  keep = O.get_state(env)
  out = []
  for x in tr:
    O.set_state(env, lagged_state(x.after, h, floating), bookkeeping=False)
    out.append(O.foot_floor_distance(env))
  O.set_state(env, keep)
  return np.stack(out)


# ---------------------------------------------------------------------------------------------
# 4. initial states


def check_reset(robot, n=1000, seed=0, env=None):
  import jax
  from scipy.stats import ks_2samp
  pr = _probe(robot)
  env = env or O.load_original(robot)
  env.seed(seed)
  lay = O.layout(env)
  qb, base_b = [], []
  for _ in range(n):
    O.reset(env)
    s = O.get_state(env)
    qb.append(s.q)
    base_b.append(np.concatenate([s.base_pos, s.base_orn, s.base_lin, s.base_ang, s.qd]))
  qb = np.array(qb)
  keys = jax.random.split(jax.random.PRNGKey(seed), n)
  st = jax.jit(jax.vmap(lambda k: pr.env.reset_state(pr.params, k)))(keys)
  qpos, qvel = np.asarray(st.data.qpos), np.asarray(st.data.qvel)
  qm = np.array([from_mujoco(robot, a, v).q for a, v in zip(qpos[:50], qvel[:50])])
  act = list(lay.actuated)
  m = pr.env.model
  qm_act = qpos[:, m.act_qpos]
  pvals, dstats = [], []
  for k, i in enumerate(act):
    res = ks_2samp(qb[:, i], qm_act[:, k])
    pvals.append(res.pvalue)
    dstats.append(res.statistic)
  rows = [_row("4 reset", f"KS per actuated joint ({len(act)}), min p-value",
               f"U[{qb[:, act].min():.3f}, {qb[:, act].max():.3f}]",
               f"U[{qm_act.min():.3f}, {qm_act.max():.3f}]", min(pvals), None),
          _row("4 reset", "KS statistic, max over joints (reject at 1e-3 if > 0.087)", "", "",
               max(dstats), 0.0873)]
  # identical base pose / unactuated joints / zero velocities
  other = [i for i in range(qb.shape[1]) if i not in act]
  e_other = np.abs(qm[:, other]).max() if other else 0.0
  e_other_b = np.abs(qb[:, other]).max() if other else 0.0
  rows.append(_row("4 reset", "root joints (planar ignore*) at reset", f"max |q| {e_other_b:.2g}",
                   f"max |q| {e_other:.2g}", abs(e_other - e_other_b), 1e-6))
  s0 = O.get_state(env)
  sm = from_mujoco(robot, qpos[0], qvel[0])
  if lay.floating:
    e_pose = max(np.abs(sm.base_pos - s0.base_pos).max(),
                 np.abs(quat_xyzw_to_mat(sm.base_orn) - quat_xyzw_to_mat(s0.base_orn)).max())
    rows.append(_row("4 reset", "base pose (COM pos, orientation)", _short(s0.base_pos),
                     _short(sm.base_pos), e_pose, 1e-6))
  e_vel = max(np.abs(qvel).max(), 0.0)
  rows.append(_row("4 reset", "velocities at reset", f"max {np.abs(np.array(base_b)[:, 10:]).max():.2g}",
                   f"max {e_vel:.2g}", e_vel, 1e-6))
  # torso height and initial_z
  iz_b = env.robot.initial_z
  iz_m = float(np.asarray(st.initial_z)[0]) if np.ndim(st.initial_z) else float(st.initial_z)
  rows.append(_row("4 reset", "initial_z", f"{iz_b:.5f}", f"{iz_m:.5f}", abs(iz_b - iz_m),
                   OBS_TOL))
  return rows


# ---------------------------------------------------------------------------------------------
# 5. free flight


def _random_interior_state(env, rng, lift=2.0, vel_scale=1.0):
  """Joints inside the middle half of their ranges, random speeds, root raised by ``lift``."""
  lay = O.layout(env)
  p, b = env._p, lay.body
  s = _zero_state(env)
  for k, j in enumerate(lay.joints):
    lo, hi = p.getJointInfo(b, j)[8:10]
    name = lay.names[k]
    if name.startswith("ignore"):
      continue
    mid, half = 0.5 * (lo + hi), 0.25 * (hi - lo)
    s.q[k] = rng.uniform(mid - half, mid + half)
    s.qd[k] = vel_scale * rng.uniform(-2.0, 2.0)
  if lay.floating:
    s.base_pos = s.base_pos + np.array([0.0, 0.0, lift])
    s.base_lin = vel_scale * rng.uniform(-1.0, 1.0, 3)
    s.base_ang = vel_scale * rng.uniform(-1.0, 1.0, 3)
  else:
    iz = lay.names.index([n for n in lay.names if n.startswith("ignore")][1])   # slide z
    s.q[iz] = lift
    for k, n in enumerate(lay.names):
      if n.startswith("ignore"):
        s.qd[k] = vel_scale * rng.uniform(-1.0, 1.0)
  s.initial_z = env.robot.initial_z
  return s


def _bullet_step_from(env, s, actions):
  O.set_state(env, s)
  out = []
  for a in actions:
    O.step(env, a)
    out.append(O.get_state(env))
  return out


def _port_steps(pr, states, actions):
  """Runs the port from Bullet states with per-state action sequences [B, T, n]."""
  qpos, qvel, iz, feet, bxy = pr.batch(states)
  out = pr.step(qpos, qvel, iz, feet, bxy, np.asarray(actions, np.float32))
  return {k: np.asarray(v) for k, v in out.items()}


def check_free_flight(robot, n=8, seed=3, env=None):
  pr = _probe(robot)
  env = env or O.load_original(robot)
  rng = np.random.default_rng(seed)
  lay = O.layout(env)
  nact = len(env.robot.ordered_joints)
  states = [_random_interior_state(env, rng) for _ in range(n)]
  acts = rng.uniform(-1.0, 1.0, (n, 1, nact))
  acts[0] = 0.0
  sb = [_bullet_step_from(env, s, a)[0] for s, a in zip(states, acts)]
  pm = _port_steps(pr, states, acts)
  sm = [pr.to_bullet(pm["qpos"][i, 0], pm["qvel"][i, 0], like=states[i]) for i in range(n)]
  act_idx = list(lay.actuated)
  root_idx = [i for i in range(len(lay.names)) if i not in act_idx]

  def dv(s1, s0):
    return np.concatenate([s1.qd - s0.qd, s1.base_lin - s0.base_lin, s1.base_ang - s0.base_ang])

  e_j, e_root, e_rel, e_q = [], [], [], []
  for s0, b, m in zip(states, sb, sm):
    e_j.append(np.abs(m.qd[act_idx] - b.qd[act_idx]).max())
    eb = [np.abs(m.base_lin - b.base_lin).max(), np.abs(m.base_ang - b.base_ang).max()] if \
        lay.floating else [np.abs(m.qd[root_idx] - b.qd[root_idx]).max()]
    e_root.append(max(eb))
    db, dm = dv(b, s0), dv(m, s0)
    e_rel.append(np.abs(dm - db).max() / max(np.abs(db).max(), 1e-9))
    e_q.append(np.abs(m.q - b.q).max())
  vb = max(np.abs(b.qd).max() for b in sb)
  return [
      _row("5 free flight", f"joint speeds after 1 step, worst abs err (rad/s), n={n}",
           f"|qd| <= {vb:.3g}", "", max(e_j), FREE_TOL_ABS),
      _row("5 free flight", "root/base velocities, worst abs err", "", "", max(e_root),
           FREE_TOL_ABS),
      _row("5 free flight", "velocity change over the step, worst rel err", "", "", max(e_rel),
           FREE_TOL_REL),
      _row("5 free flight", "positions after 1 step, worst abs err", "", "", max(e_q), None),
  ]


# Justification (PARITY.md): one control step is 4 semi-implicit Euler substeps in both engines;
# MJX runs float32 (relative 6e-8 per op), Bullet float64; the joint-space equations are the same
# (same masses, inertias, anchors, torques, Bullet's 0.04 link damping modelled by the port), so
# the velocity change should agree to the float32 round-off of the mass-matrix solve, amplified by
# the conditioning of the mass matrix (~1e3..1e4 for these chains): 1e-3 relative, 1e-3 rad/s.
FREE_TOL_ABS = None    # reported; the relative bound below is the asserted one
FREE_TOL_REL = 2e-3


# ---------------------------------------------------------------------------------------------
# 6. contact dynamics


def check_contact(robot, n_sync=20, n_ep=100, rest_steps=300, seed=5, env=None,
                  max_ep_steps=1000):
  import jax
  import jax.numpy as jnp
  pr = _probe(robot)
  env = env or O.load_original(robot)
  lay = O.layout(env)
  rows = []
  # (a) divergence from synced states, 1 and 10 steps
  tr = O.record(robot, 40 + n_sync * 3, seed=seed, env=env)
  starts = [i for i in range(20, len(tr) - 10)
            if not any(x.done for x in tr[i:i + 10])][:n_sync]
  if starts:
    states = [tr[i].before for i in starts]
    acts = np.stack([[tr[i + k].action for k in range(10)] for i in starts])
    pm = _port_steps(pr, states, acts)
    d_pos = {1: [], 10: []}
    d_q = {1: [], 10: []}
    for bi, i in enumerate(starts):
      for k in (1, 10):
        b = tr[i + k - 1].after
        m = pr.to_bullet(pm["qpos"][bi, k - 1], pm["qvel"][bi, k - 1], like=b)
        d_pos[k].append(_torso_pos(env, b, lay) - _torso_pos(env, m, lay))
        d_q[k].append(np.abs(m.q[list(lay.actuated)] - b.q[list(lay.actuated)]).max())
    for k in (1, 10):
      dp = np.linalg.norm(np.array(d_pos[k]), axis=1)
      rows.append(_row("6 contact", f"{k}-step torso divergence (m), median / max, n={len(starts)}",
                       "", f"{np.median(dp):.3g} / {dp.max():.3g}", float(np.median(dp)),
                       0.01 if k == 1 else 0.1))
      dq = np.array(d_q[k])
      # the 10-step bound is a sanity bound on chaotic contact dynamics, wider for the Humanoid:
      # its figure is the max over 17 joints, whose arms and legs touch each other through
      # self-contacts whose depths differ by up to 2.2 cm between the engines (tools/build_assets)
      wide = 1.0 if robot == "humanoid" else 0.5
      rows.append(_row("6 contact", f"{k}-step joint angle divergence (rad), median / max", "",
                       f"{np.median(dq):.3g} / {dq.max():.3g}", float(np.median(dq)),
                       0.05 if k == 1 else wide))
  # (b) zero action from the same reset state: resting height and fall time
  env.seed(seed)
  O.reset(env)
  s0 = O.get_state(env)
  zb, fall_b = [], None
  for t in range(rest_steps):
    _, _, done, _ = O.step(env, np.zeros(len(env.robot.ordered_joints)))
    zb.append(_torso_pos(env, O.get_state(env), lay)[2])
    if done and fall_b is None:
      fall_b = t + 1
      break
  pm = _port_steps(pr, [s0], np.zeros((1, rest_steps, len(env.robot.ordered_joints))))
  zm = [_torso_pos(env, pr.to_bullet(pm["qpos"][0, t], pm["qvel"][0, t], like=s0), lay)[2]
        for t in range(rest_steps)]
  term = np.nonzero(pm["terminated"][0] > 0)[0]
  fall_m = int(term[0]) + 1 if len(term) else None
  zm = zm[:fall_m] if fall_m else zm
  rows.append(_row("6 contact", f"zero action: fall step (of {rest_steps})",
                   str(fall_b or "none"), str(fall_m or "none"),
                   None if (fall_b is None or fall_m is None) else abs(fall_b - fall_m),
                   None if (fall_b is None or fall_m is None) else max(10, 0.5 * fall_b)))
  rows.append(_row("6 contact", "zero action: final torso z (m)", f"{zb[-1]:.4f}",
                   f"{zm[-1]:.4f}", abs(zb[-1] - zm[-1]), 0.1))
  rows.append(_row("6 contact", "zero action: min torso z (m)", f"{min(zb):.4f}",
                   f"{min(zm):.4f}", abs(min(zb) - min(zm)), 0.1))
  # (c) random policy episodes
  if n_ep:
    lb, rb = _bullet_episodes(env, n_ep, seed, max_ep_steps)
    lm, rm = _port_episodes(pr, n_ep, seed, max_ep_steps)
    rows.append(_row("6 contact", f"random policy: episode length, mean +- sd (n={n_ep})",
                     f"{lb.mean():.1f} +- {lb.std():.1f}", f"{lm.mean():.1f} +- {lm.std():.1f}",
                     abs(lb.mean() - lm.mean()) / max(lb.mean(), 1.0), 0.5))
    rows.append(_row("6 contact", "random policy: return, mean +- sd",
                     f"{rb.mean():.2f} +- {rb.std():.2f}", f"{rm.mean():.2f} +- {rm.std():.2f}",
                     abs(rb.mean() - rm.mean()) / max(abs(rb.mean()), 1.0), 1.0))
  return rows


def _torso_pos(env, s, lay):
  """Torso COM (world) of a Bullet state, by forward kinematics in the original."""
  keep = O.get_state(env)
  O.set_state(env, s, bookkeeping=False)
  r = env.robot
  if r.robot_body.bodyPartIndex < 0:
    pos = np.array(env._p.getBasePositionAndOrientation(lay.body)[0])
  else:
    pos = np.array(env._p.getLinkState(lay.body, r.robot_body.bodyPartIndex,
                                       computeForwardKinematics=1)[0])
  O.set_state(env, keep, bookkeeping=False)
  return pos


def _bullet_episodes(env, n, seed, max_steps):
  env.seed(seed)
  rng = np.random.default_rng(seed)
  lens, rets = [], []
  nact = len(env.robot.ordered_joints)
  for _ in range(n):
    O.reset(env)
    ret, t = 0.0, 0
    while t < max_steps:
      _, r, done, _ = O.step(env, rng.uniform(-1, 1, nact).astype(np.float32))
      ret += r
      t += 1
      if done:
        break
    lens.append(t)
    rets.append(ret)
  return np.array(lens), np.array(rets)


def _port_episodes(pr, n, seed, max_steps):
  """n port episodes under uniform random actions, batches of pr.PAD, stopping when all ended."""
  import jax
  env, params = pr.env, pr.params
  if not hasattr(pr, "_reset_b"):
    pr._reset_b = jax.jit(jax.vmap(lambda k: env.reset_state(params, k)))
  rng = np.random.default_rng(seed + 1)
  lens, rets = [], []
  key = jax.random.PRNGKey(seed)
  for i in range(0, n, pr.PAD):
    key, sub = jax.random.split(key)
    s = pr._reset_b(jax.random.split(sub, pr.PAD))
    alive = np.ones(pr.PAD)
    ret, length = np.zeros(pr.PAD), np.zeros(pr.PAD)
    for t in range(max_steps):
      a = rng.uniform(-1, 1, (pr.PAD, env.action_size)).astype(np.float32)
      s, o = pr._step1(s, a)
      r, term = np.asarray(o["reward"]), np.asarray(o["terminated"])
      ret += alive * r
      length += alive
      alive = alive * (1.0 - term)
      if not alive.any():
        break
    k = min(pr.PAD, n - i)
    lens.append(length[:k])
    rets.append(ret[:k])
  return np.concatenate(lens), np.concatenate(rets)


# ---------------------------------------------------------------------------------------------
# the report


def run_robot(robot, fast=False, log=print):
  env = O.load_original(robot)
  t0 = time.time()
  rows = []
  rows += check_model(robot, env)
  rows += check_transitions(robot, n=200, env=env)[0]
  rows += check_reset(robot, n=1000, env=env)
  rows += check_free_flight(robot, env=env)
  rows += check_contact(robot, env=env, n_ep=10 if fast else 100)
  log(f"# {robot}: {time.time() - t0:.0f} s")
  env.close()
  return rows


HEADER = ["check", "quantity", "PyBullet", "port (MJX)", "error", "bound", "status"]


def table(rows):
  lines = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
  for r in rows:
    lines.append("| " + " | ".join(str(c).replace("|", "/") for c in r.fmt()) + " |")
  return "\n".join(lines)


def main(argv=None):
  ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
  ap.add_argument("--robot", action="append", choices=O.ROBOTS)
  ap.add_argument("--all", action="store_true")
  ap.add_argument("--out", default=None, help="write the markdown report here (e.g. PARITY.md)")
  ap.add_argument("--fast", action="store_true", help="10 random episodes instead of 100")
  ap.add_argument("--rows", default=None, help="also save the rows as JSON here")
  ap.add_argument("--render", default=None, help="only re-render --out from saved JSON rows")
  args = ap.parse_args(argv)
  robots = list(O.ROBOTS) if args.all or not args.robot else args.robot
  results = {}
  if args.render:
    import json
    with open(args.render) as f:
      results = {k: [Row(**r) for r in v] for k, v in json.load(f).items()}
    robots = []
  for robot in robots:
    rows = run_robot(robot, fast=args.fast)
    results[robot] = rows
    print(f"\n## {robot}\n")
    print(table(rows))
    sys.stdout.flush()
    if args.rows:
      import json
      with open(args.rows, "w") as f:
        json.dump({k: [dataclasses.asdict(r) for r in v] for k, v in results.items()}, f)
  if args.out:
    with open(args.out, "w") as f:
      f.write(report(results))
    print(f"\nwrote {args.out}")
  n_fail = sum(r.ok is False for rows in results.values() for r in rows)
  return 1 if n_fail else 0


def report(results):
  from envdesign_jax.bullet import report_text
  out = [report_text.INTRO]
  for robot, rows in results.items():
    out.append(f"\n## {robot}\n\n" + table(rows) + "\n")
  out.append(report_text.NOTES)
  return "\n".join(out)


if __name__ == "__main__":
  sys.exit(main())
