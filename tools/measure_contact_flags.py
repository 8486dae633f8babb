#!/usr/bin/env python
"""Measure the originals' foot-contact flags (issue 11) and hold the port's against them.

    PYTHONPATH=. python tools/measure_contact_flags.py                 # everything, all robots
    PYTHONPATH=. python tools/measure_contact_flags.py --robot hopper --episodes 20
    PYTHONPATH=. python tools/measure_contact_flags.py --no-scan --no-rollout   # episodes only

1. Static scan (Bullet): the ORIGINAL env's own flag code decides (gym_locomotion_envs.step:
   ``robot.feet_contact[i] = 1`` iff ``(floor body, -1)`` is among ``f.contact_list()``, i.e.
   ``getContactPoints`` of the foot link, read after the last substep's collision detection).
   The robot is frozen in a pose (4 poses: the reset pose and 3 random joint configurations),
   shifted vertically so that the foot's lowest point (``getClosestPoints`` to the floor) is at
   height h, and ``performCollisionDetection`` is run; h goes from +15 mm down to -2 mm and back
   in 0.1 mm steps (the manifold persists between calls, so a hysteresis would show). The table
   gives the highest h flagged on the way down and the lowest h unflagged on the way up, with
   the asset's flag distance (the foot geoms' margin = gap, build_assets.assemble.flag_distance).
2. Rule in motion (Bullet): random-action transitions of the original; each foot's distance
   at the configuration of the last substep's collision detection (one substep before the
   recorded state, envdesign_jax.parity.port.lagged_state) against the flag the original set:
   the rule "flag iff distance < d" is checked step by step.
3. Random-policy episodes in each engine (Bullet; the port with the flag distances of the asset,
   "after"; the port with every flag distance 0, the port's old rule, "before"): per-foot
   fraction of steps flagged, HalfCheetah's alive per step, returns (Welch's t-test), with the
   parity suite's own episode code (envdesign_jax/parity/checks/episodes.py).
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx
from scipy.stats import ttest_ind

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from envdesign_jax.env.model import load_model  # noqa: E402
from envdesign_jax.parity import bridge as O  # noqa: E402
from envdesign_jax.parity.checks.episodes import bullet_episodes, port_episodes  # noqa: E402
from envdesign_jax.parity.checks.transitions import _foot_dist_lagged  # noqa: E402
from envdesign_jax.parity.port import Port  # noqa: E402

MM = 1e3


def asset_flag_dist(robot):
  """[n_feet] the flag distance the port reads for each foot (max over the foot's geoms)."""
  m = load_model(robot)
  return np.array([float(np.max(m.geom_flag_dist[m.foot_of_geom[:, i]], initial=0.0))
                   for i in range(m.foot_of_geom.shape[1])])


# ---------------------------------------------------------------------------------------------
# 1. static scan


def _flag(env, f):
  return int(bool(env.ground_ids & set((x[2], x[4]) for x in f.contact_list())))


def scan(robot, n_random_poses=3, top=0.015, bottom=-0.002, step=1e-4, seed=0):
  env = O.load_original(robot)
  p, r = env._p, env.robot
  lay = O.layout(env)
  b = lay.body
  floor = r.parts["floor"]
  fb = floor.bodies[floor.bodyIndex]
  iz = None if lay.floating else [k for k, n in enumerate(lay.names) if n.startswith("ignore")][1]

  def dist(li):
    return min([c[8] for c in p.getClosestPoints(b, fb, 10.0, li, -1)], default=10.0)

  def place(s0, li, h):
    s = s0.copy()
    for _ in range(2):
      O.set_state(env, s, bookkeeping=False)
      dz = h - dist(li)
      if iz is None:
        s.base_pos = s.base_pos + np.array([0.0, 0.0, dz])
      else:
        s.q[iz] += dz
    O.set_state(env, s, bookkeeping=False)
    assert abs(dist(li) - h) < 1e-9

  rng = np.random.default_rng(seed)
  O.reset(env)
  base = O.get_state(env)
  poses = [base]
  for _ in range(n_random_poses):
    s = base.copy()
    for k, n in enumerate(lay.names):
      if not n.startswith("ignore"):
        lo, hi = p.getJointInfo(b, lay.joints[k])[8:10]
        s.q[k] = rng.uniform(lo, hi) if lo < hi else rng.uniform(-1, 1)
    poses.append(s)
  n = int(round((top - bottom) / step))
  hs = top - step * np.arange(n + 1)
  out = []
  for fi, f in enumerate(r.feet):
    li = f.bodyPartIndex
    ons, offs, monotone = [], [], True
    for s0 in poses:
      place(s0, li, 0.5)
      p.performCollisionDetection()
      down = []
      for h in hs:
        place(s0, li, h)
        p.performCollisionDetection()
        down.append(_flag(env, f))
      up = []
      for h in hs[::-1]:
        place(s0, li, h)
        p.performCollisionDetection()
        up.append(_flag(env, f))
      down, up = np.array(down), np.array(up)
      monotone &= bool(np.all(np.diff(down) >= 0) and np.all(np.diff(up) <= 0))
      ons.append(hs[np.argmax(down == 1)] if down.any() else np.nan)
      offs.append(hs[::-1][np.argmax(up == 0)] if (up == 0).any() else np.nan)
    out.append(dict(foot=r.foot_list[fi], on=np.array(ons), off=np.array(offs),
                    monotone=monotone, n_poses=len(poses)))
  env.close()
  return out


# ---------------------------------------------------------------------------------------------
# 2. the rule in motion


def rollout_rule(robot, n_steps, d, seed=1):
  env = O.load_original(robot, seed)
  tr = O.record(robot, n_steps, seed=seed, env=env)
  lay = O.layout(env)
  fd = _foot_dist_lagged(env, tr, env.scene.timestep, lay.floating)
  fb = np.stack([x.after.feet_contact for x in tr]) > 0.5
  pred = fd < d[None, :]
  rows = []
  for i, name in enumerate(env.robot.foot_list):
    bad = pred[:, i] != fb[:, i]
    rows.append(dict(foot=name, bullet=fb[:, i].mean(), rule=pred[:, i].mean(),
                     mismatch=int(bad.sum()), n=len(tr),
                     bad_d=(fd[bad, i] - d[i]) * MM if bad.any() else np.array([])))
  env.close()
  return rows


# ---------------------------------------------------------------------------------------------
# 3. random-policy episodes


def episodes(robot, n, seed=5, max_steps=1000):
  """Bullet, the port before (every flag distance 0) and after: checks/episodes.Episodes each."""
  env = O.load_original(robot)
  out = {"Bullet": bullet_episodes(env, n, seed, max_steps)}
  env.close()
  for name, before in (("port before", True), ("port after", False)):
    pr = Port(robot)
    if before:
      pr.env.model = dataclasses.replace(
          pr.env.model, geom_flag_dist=np.zeros_like(pr.env.model.geom_flag_dist))
    out[name] = port_episodes(pr, n, seed, max_steps)
  return out


def mjx_gap_check(robot, n_steps=300, seed=0):
  """max |qpos| difference over ``n_steps`` mjx.steps under random torques between the asset as
  written (foot margin = gap = d) handed to MJX unchanged, and the model the env hands MJX
  (margin - gap, gap 0): nonzero because MJX's JAX collision driver ignores gap."""
  m = load_model(robot)
  rng = np.random.default_rng(seed)
  ctrl = jnp.asarray(rng.uniform(-1, 1, (n_steps, m.mj.nu)), jnp.float32)
  out = []
  for mx in (mjx.put_model(m.mj), m.mx):
    def run(mx=mx):
      d = mjx.make_data(mx)
      def body(d, u):
        d = mjx.step(mx, d.replace(ctrl=u))
        return d, d.qpos
      return jax.lax.scan(body, d, ctrl)[1]
    out.append(np.asarray(jax.jit(run)()))
  return float(np.abs(out[0] - out[1]).max())


# ---------------------------------------------------------------------------------------------


def main(argv=None):
  ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
  ap.add_argument("--robot", action="append", choices=O.ROBOTS)
  ap.add_argument("--no-scan", action="store_true")
  ap.add_argument("--no-rollout", action="store_true")
  ap.add_argument("--rollout-steps", type=int, default=1000)
  ap.add_argument("--episodes", type=int, default=100, help="0: no episodes")
  ap.add_argument("--mjx-gap-check", action="store_true",
                  help="also show that MJX given margin = gap pushes before contact")
  ap.add_argument("--poses", type=int, default=3, help="random poses per scan (plus reset pose)")
  args = ap.parse_args(argv)
  robots = args.robot or list(O.ROBOTS)
  ok = True
  for robot in robots:
    t0 = time.time()
    print(f"\n## {robot}")
    d = asset_flag_dist(robot)
    feet = O.load_original(robot).robot.foot_list
    if args.mjx_gap_check:
      print(f"\n0. MJX with the asset's margin = gap unchanged vs the env's model: max |qpos diff| "
            f"over 300 steps = {mjx_gap_check(robot):.3g}")
    if not args.no_scan:
      print("\n1. static scan (Bullet, 0.1 mm steps, flag switches; "
            "asset d = foot geoms' margin = gap)")
      print("| foot | on at h <= (mm) | off at h >= (mm) | hysteresis (mm) | poses "
            "| asset d (mm) | d in (on, off] |")
      print("|---|---|---|---|---|---|---|")
      for row, di in zip(scan(robot, args.poses), d):
        on, off = np.nanmax(row["on"]), np.nanmin(row["off"])
        same = np.allclose(row["on"], row["on"][0]) and np.allclose(row["off"], row["off"][0])
        hyst = max(0.0, round(off - on - 1e-4, 7))
        inside = on < di <= off + 1e-12
        ok &= bool(inside)
        print(f"| {row['foot']} | {on * MM:.1f} | {off * MM:.1f} | {hyst * MM:.1f}"
              f"{'' if row['monotone'] else ' (non-monotone)'} | {row['n_poses']}"
              f"{' same' if same else ' DIFFER'} | {di * MM:.3f} | {'yes' if inside else 'NO'} |")
    if not args.no_rollout:
      print(f"\n2. the rule 'flag iff lagged distance < d' on {args.rollout_steps} random-action "
            "transitions of the original")
      print("| foot | Bullet flagged | rule | mismatches | mismatch distance - d (mm) |")
      print("|---|---|---|---|---|")
      for row in rollout_rule(robot, args.rollout_steps, d):
        bd = row["bad_d"]
        rng = f"[{bd.min():.2f}, {bd.max():.2f}]" if bd.size else ""
        print(f"| {row['foot']} | {row['bullet']:.3f} | {row['rule']:.3f} | "
              f"{row['mismatch']}/{row['n']} | {rng} |")
    if args.episodes:
      n = args.episodes
      res = episodes(robot, n)
      print(f"\n3. random policy, {n} episodes per engine: fraction of steps each foot is flagged")
      print("| foot | Bullet | port before | port after | after - Bullet (bound 0.05) |")
      print("|---|---|---|---|---|")
      for i, name in enumerate(feet):
        e = res["port after"].flags[i] - res["Bullet"].flags[i]
        ok &= abs(e) <= 0.05
        print(f"| {name} | {res['Bullet'].flags[i]:.3f} | {res['port before'].flags[i]:.3f} | "
              f"{res['port after'].flags[i]:.3f} | {e:+.3f} {'ok' if abs(e) <= 0.05 else 'FAIL'} |")
      print("\n| engine | return mean +- sd | episode length | alive per step "
            "| Welch t vs Bullet (p) |")
      print("|---|---|---|---|---|")
      for k, v in res.items():
        t = "" if k == "Bullet" else "t = {:.2f} (p = {:.3g})".format(
            *ttest_ind(v.ret, res["Bullet"].ret, equal_var=False))
        print(f"| {k} | {v.ret.mean():.2f} +- {v.ret.std():.2f} | {v.length.mean():.1f} | "
              f"{v.alive:+.3f} | {t} |")
    print(f"\n({robot}: {time.time() - t0:.0f} s)")
    sys.stdout.flush()
  return 0 if ok else 1


if __name__ == "__main__":
  sys.exit(main())
