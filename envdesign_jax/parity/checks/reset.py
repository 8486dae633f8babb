"""Check 4, initial states: the reset distributions of the original and the port.

Two-sample KS per actuated joint over 1000 resets each; the root pose, the unactuated joints, the
velocities and initial_z compared exactly.
"""
from __future__ import annotations

import jax
import numpy as np
from scipy.stats import ks_2samp

from envdesign_jax.parity import bridge as O
from envdesign_jax.parity import tolerances as T
from envdesign_jax.parity.convert import from_mujoco, quat_xyzw_to_mat
from envdesign_jax.parity.port import get_port
from envdesign_jax.parity.rows import row, short


def check_reset(robot, n=1000, seed=0, env=None):
  """Rows of check 4: ``n`` resets of the original and of the port (seed ``seed``)."""
  pr = get_port(robot)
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
  st = pr.reset_batch(keys)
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
  rows = [row("4 reset", f"KS per actuated joint ({len(act)}), min p-value",
               f"U[{qb[:, act].min():.3f}, {qb[:, act].max():.3f}]",
               f"U[{qm_act.min():.3f}, {qm_act.max():.3f}]", min(pvals), None),
          row("4 reset", "KS statistic, max over joints (reject at 1e-3 if > 0.087)", "", "",
               max(dstats), T.KS_STAT_MAX)]
  # identical base pose / unactuated joints / zero velocities
  other = [i for i in range(qb.shape[1]) if i not in act]
  e_other = np.abs(qm[:, other]).max() if other else 0.0
  e_other_b = np.abs(qb[:, other]).max() if other else 0.0
  rows.append(row("4 reset", "root joints (planar ignore*) at reset", f"max |q| {e_other_b:.2g}",
                   f"max |q| {e_other:.2g}", abs(e_other - e_other_b), T.RESET_EXACT))
  s0 = O.get_state(env)
  sm = from_mujoco(robot, qpos[0], qvel[0])
  if lay.floating:
    e_pose = max(np.abs(sm.base_pos - s0.base_pos).max(),
                 np.abs(quat_xyzw_to_mat(sm.base_orn) - quat_xyzw_to_mat(s0.base_orn)).max())
    rows.append(row("4 reset", "base pose (COM pos, orientation)", short(s0.base_pos),
                     short(sm.base_pos), e_pose, T.RESET_EXACT))
  e_vel = max(np.abs(qvel).max(), 0.0)
  v_b = np.abs(np.array(base_b)[:, 10:]).max()
  rows.append(row("4 reset", "velocities at reset", f"max {v_b:.2g}", f"max {e_vel:.2g}", e_vel,
                  T.RESET_EXACT))
  # torso height and initial_z
  iz_b = env.robot.initial_z
  iz_m = float(np.asarray(st.initial_z)[0]) if np.ndim(st.initial_z) else float(st.initial_z)
  rows.append(row("4 reset", "initial_z", f"{iz_b:.5f}", f"{iz_m:.5f}", abs(iz_b - iz_m),
                   T.OBS_ABS))
  return rows
