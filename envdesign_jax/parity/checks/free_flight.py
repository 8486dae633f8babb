"""Check 5, free flight: one control step held clear of the floor, in both engines.

No contact is involved: both engines integrate the same joint-space equations; the velocity
change over the step is asserted (tolerances.FREE_REL says why 0.2 %).
"""
from __future__ import annotations

import numpy as np

from envdesign_jax.parity import bridge as O
from envdesign_jax.parity import tolerances as T
from envdesign_jax.parity.port import get_port
from envdesign_jax.parity.rows import row


def _random_interior_state(env, rng, lift=2.0, vel_scale=1.0):
  """Joints inside the middle half of their ranges, random speeds, root raised by ``lift``."""
  lay = O.layout(env)
  p, b = env._p, lay.body
  s = O.zero_state(env)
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
  """The original stepped from ``s`` over ``actions``: the Bullet state after each step."""
  O.set_state(env, s)
  out = []
  for a in actions:
    O.step(env, a)
    out.append(O.get_state(env))
  return out


def port_steps(pr, states, actions):
  """Runs the port from Bullet states with per-state action sequences [B, T, n]."""
  qpos, qvel, iz, feet, bxy = pr.batch(states)
  out = pr.step(qpos, qvel, iz, feet, bxy, np.asarray(actions, np.float32))
  return {k: np.asarray(v) for k, v in out.items()}


def check_free_flight(robot, n=8, seed=3, env=None):
  """Rows of check 5: one control step from ``n`` states clear of the floor in each engine."""
  pr = get_port(robot)
  env = env or O.load_original(robot)
  rng = np.random.default_rng(seed)
  lay = O.layout(env)
  nact = len(env.robot.ordered_joints)
  states = [_random_interior_state(env, rng) for _ in range(n)]
  acts = rng.uniform(-1.0, 1.0, (n, 1, nact))
  acts[0] = 0.0
  sb = [_bullet_step_from(env, s, a)[0] for s, a in zip(states, acts)]
  pm = port_steps(pr, states, acts)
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
      row("5 free flight", f"joint speeds after 1 step, worst abs err (rad/s), n={n}",
           f"|qd| <= {vb:.3g}", "", max(e_j), T.FREE_ABS),
      row("5 free flight", "root/base velocities, worst abs err", "", "", max(e_root),
           T.FREE_ABS),
      row("5 free flight", "velocity change over the step, worst rel err", "", "", max(e_rel),
           T.FREE_REL),
      row("5 free flight", "positions after 1 step, worst abs err", "", "", max(e_q), None),
  ]
