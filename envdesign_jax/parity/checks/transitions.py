"""Checks 2 and 3, observation, reward and termination, on recorded transitions of the original.

The port's own ``step_from_data`` runs on the recorded next state (its data laid out as
``mjx.step`` leaves it) with the previous state's bookkeeping (parity/port.py), beside
``LaggedReadings``, the pure observation/reward functions fed Bullet's lagged link reads.
"""
from __future__ import annotations

import functools

import jax
import numpy as np

from envdesign_jax import reward as R
from envdesign_jax.parity import bridge as O
from envdesign_jax.parity import tolerances as T
from envdesign_jax.parity.port import LaggedReadings, get_port, lagged_state
from envdesign_jax.parity.rows import row, short, span


@functools.cache
def _both_judges(robot, floating):
  """The port's judge and the lag model's, jitted together (one compile for both)."""
  pr = get_port(robot)
  lr = LaggedReadings(pr, floating)
  return jax.jit(lambda *a: (pr.judge_fn(*a), lr.judge_fn(*a)))


def check_transitions(robot, n=200, seed=1, env=None, transitions=None):
  """Rows of checks 2 and 3 on ``n`` recorded random-action transitions (or ``transitions``), and
  the arrays they were computed from."""
  pr = get_port(robot)
  env = env or O.load_original(robot)
  tr = transitions or O.record(robot, n, seed=seed, env=env)
  lay = O.layout(env)
  h = env.scene.timestep
  b0 = pr.batch([x.before for x in tr])
  b1 = pr.batch([x.after for x in tr])
  lag = pr.batch([lagged_state(x.after, h, lay.floating) for x in tr])
  acts = np.stack([x.action for x in tr]).astype(np.float32)
  as_is, lagd = _both_judges(robot, lay.floating)(b1[0], lag[0], b1[1], b0[2], b0[3], b0[4],
                                                  acts)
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
    rows.append(row("2 obs", f"{name}: port as is", span(obs_b[:, idx]), "", e_as, T.OBS_ABS))
    rows.append(row("2 obs", f"{name}: port + Bullet link lag", "", "", e_lag, T.OBS_ABS,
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
  rows.append(row("2 obs", "joint_positions feature: joint xyz - torso COM (m)", span(jp_b), "",
                   np.abs(jp_m - jp_b).max(), T.OBS_ABS))
  # contact flags (distance at the geometry of the last substep's collision): Bullet's own flags
  # against the rule "distance < the foot's flag distance d", and the port's flags against
  # Bullet's away from d (within FLAG_BAND of it float32 distances may fall either side)
  fd = _foot_dist_lagged(env, tr, h, lay.floating)
  fb = np.stack([x.after.feet_contact for x in tr])
  d = pr.flag_dist[None, :]
  rule = (fd < d).astype(fb.dtype)
  rows.append(row("2 obs", f"foot flags: Bullet's vs the rule distance < d, d = "
                   f"{short(pr.flag_dist * 1e3)} mm", f"{int(fb.sum())} on",
                   f"{int(rule.sum())} on",
                   int(np.sum(rule != fb)), T.EXACT))
  clear = np.abs(fd - d) > T.FLAG_BAND
  mism = (lagd["feet"] != fb) & clear
  rows.append(row("2 obs", f"foot contact flags, |distance - d| > 0.5 mm "
                   f"({int(clear.sum())}/{clear.size})",
                   f"{int(fb[clear].sum())} on", f"{int(lagd['feet'][clear].sum())} on",
                   int(mism.sum()), T.EXACT))
  amb = ~clear
  rows.append(row("2 obs", f"foot contact flags, |distance - d| <= 0.5 mm ({int(amb.sum())})",
                   f"{int(fb[amb].sum())} on", f"{int(lagd['feet'][amb].sum())} on",
                   int(((lagd["feet"] != fb) & amb).sum()), None))
  for i, k in enumerate(R.TERMS):
    rows.append(row("3 reward", f"{k}: port as is", span(rew_b[:, i]), "",
                     np.abs(as_is[k] - rew_b[:, i]).max(), T.OBS_ABS))
    rows.append(row("3 reward", f"{k}: port + Bullet link lag", "", "",
                     np.abs(lagd[k] - rew_b[:, i]).max(), T.OBS_ABS, assert_=False))
  rows.append(row("3 reward", "done: port as is", f"{int(done_b.sum())} dones", "",
                   int(np.sum(as_is["terminated"] != done_b)), T.EXACT))
  rows.append(row("3 reward", "done: port + Bullet link lag", "",
                   f"{int(lagd['terminated'].sum())} dones",
                   int(np.sum(lagd["terminated"] != done_b)), T.EXACT, assert_=False))
  return rows, {"as_is": as_is, "lagged": lagd, "obs": obs_b, "rewards": rew_b, "done": done_b}


def _foot_dist_lagged(env, tr, h, floating):
  """Each foot's distance to the floor at the lagged configuration of each recorded next state
  (where the last substep's collision pass saw it)."""
  keep = O.get_state(env)
  out = []
  for x in tr:
    O.set_state(env, lagged_state(x.after, h, floating), bookkeeping=False)
    out.append(O.foot_floor_distance(env))
  O.set_state(env, keep)
  return np.stack(out)
