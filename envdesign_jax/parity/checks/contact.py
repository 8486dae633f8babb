"""Check 6, contact dynamics (the engines differ; wide bounds).

Synced states from a random-action run stepped 1 and 10 times with the recorded actions; zero
action from the same reset state; random-policy episodes in each engine.
"""
from __future__ import annotations

import numpy as np

from envdesign_jax.parity import bridge as O
from envdesign_jax.parity import tolerances as T
from envdesign_jax.parity.checks.episodes import bullet_episodes, episode_rows, port_episodes
from envdesign_jax.parity.checks.free_flight import port_steps
from envdesign_jax.parity.port import get_port
from envdesign_jax.parity.rows import row


def check_contact(robot, n_sync=20, n_ep=100, rest_steps=300, seed=5, env=None,
                  max_ep_steps=1000):
  """Rows of check 6: synced 1/10-step divergence, zero-action rest and fall, random-policy
  episodes (``n_ep`` of at most ``max_ep_steps`` steps, checks/episodes.py)."""
  pr = get_port(robot)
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
    pm = port_steps(pr, states, acts)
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
      rows.append(row("6 contact", f"{k}-step torso divergence (m), median / max, n={len(starts)}",
                       "", f"{np.median(dp):.3g} / {dp.max():.3g}", float(np.median(dp)),
                       T.TORSO_1_STEP if k == 1 else T.TORSO_10_STEPS))
      dq = np.array(d_q[k])
      # the 10-step bound is a sanity bound on chaotic contact dynamics, wider for the Humanoid
      wide = T.JOINT_10_STEPS_HUMANOID if robot == "humanoid" else T.JOINT_10_STEPS
      rows.append(row("6 contact", f"{k}-step joint angle divergence (rad), median / max", "",
                       f"{np.median(dq):.3g} / {dq.max():.3g}", float(np.median(dq)),
                       T.JOINT_1_STEP if k == 1 else wide))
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
  pm = port_steps(pr, [s0], np.zeros((1, rest_steps, len(env.robot.ordered_joints))))
  zm = [_torso_pos(env, pr.to_bullet(pm["qpos"][0, t], pm["qvel"][0, t], like=s0), lay)[2]
        for t in range(rest_steps)]
  term = np.nonzero(pm["terminated"][0] > 0)[0]
  fall_m = int(term[0]) + 1 if len(term) else None
  zm = zm[:fall_m] if fall_m else zm
  rows.append(row("6 contact", f"zero action: fall step (of {rest_steps})",
                   str(fall_b or "none"), str(fall_m or "none"),
                   None if (fall_b is None or fall_m is None) else abs(fall_b - fall_m),
                   None if (fall_b is None or fall_m is None)
                   else max(T.FALL_STEP_MIN, T.FALL_STEP_REL * fall_b)))
  rows.append(row("6 contact", "zero action: final torso z (m)", f"{zb[-1]:.4f}",
                   f"{zm[-1]:.4f}", abs(zb[-1] - zm[-1]), T.REST_Z))
  rows.append(row("6 contact", "zero action: min torso z (m)", f"{min(zb):.4f}",
                   f"{min(zm):.4f}", abs(min(zb) - min(zm)), T.REST_Z))
  # (b') zero action from the exact q = 0 pose (every joint and speed 0): a balance that only
  # roundoff and the first contact break (reported; PARITY.md note H)
  z0 = O.zero_state(env)
  O.set_state(env, z0)
  fall_b0 = None
  for t in range(rest_steps):
    _, _, done, _ = O.step(env, np.zeros(len(env.robot.ordered_joints)))
    if done:
      fall_b0 = t + 1
      break
  pm0 = port_steps(pr, [z0], np.zeros((1, rest_steps, len(env.robot.ordered_joints))))
  term0 = np.nonzero(pm0["terminated"][0] > 0)[0]
  fall_m0 = int(term0[0]) + 1 if len(term0) else None
  rows.append(row("6 contact", f"zero action from q = 0: fall step (of {rest_steps})",
                   str(fall_b0 or "none"), str(fall_m0 or "none"),
                   None if (fall_b0 is None or fall_m0 is None) else abs(fall_b0 - fall_m0),
                   None))
  # (c) random policy episodes
  if n_ep:
    eb = bullet_episodes(env, n_ep, seed, max_ep_steps)
    em = port_episodes(pr, n_ep, seed, max_ep_steps)
    rows += episode_rows(robot, env.robot.foot_list, eb, em)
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

