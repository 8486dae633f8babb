"""The MJX port evaluated on states that came from PyBullet, through the env's public hooks only.

``Port(robot)`` holds batched (vmapped, jitted once per shape) versions of:

* ``make_state``: an ``EnvState`` built from (qpos, qvel) and the original's bookkeeping
  (initial_z, the lagged feet flags, body_xy) by ``env.refreshed_data(..., collide=True)`` (the
  contacts computed, so the port's flags can be read at that state) and ``env.state_from_data``,
  as ``env.reset_state`` builds one;
* ``judge_fn``: the port's own ``env.step_from_data`` (everything an env step does after its
  physics) on data laid out as the last ``mjx.step`` leaves it at the recorded NEXT state
  (qpos/qvel final, poses and contacts computed at the configuration of the start of the last
  substep) from a state whose bookkeeping is the PREVIOUS state's. It returns exactly what
  ``step_state`` would return after physics that landed on the recorded next state: observation,
  the five reward terms, terminated, and the new feet flags, so reward and termination are checked
  as functions of (state, action, next state) with no physics involved;
* ``step``: the port's real ``step_state`` (n steps, the same action sequence for each).

The parity suite runs the originals' torque control only, so the port is ``make(robot)``.
"""
from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

import envdesign_jax as E
from envdesign_jax import observation as OB
from envdesign_jax import reward as R
from envdesign_jax.parity.convert import from_mujoco, to_mujoco


def make_state(env, params, qpos, qvel, initial_z, feet_contact, body_xy, key=None):
  """An EnvState for (qpos, qvel) with the given bookkeeping (mirrors ``reset_state``)."""
  key = jax.random.PRNGKey(0) if key is None else key
  d = env.refreshed_data(qpos, qvel, collide=True)
  return env.state_from_data(params, d, key, initial_z=initial_z, feet_contact=feet_contact,
                             body_xy=body_xy)


class Port:
  """Batched, jitted port functions for one robot (compiled once per batch shape)."""

  PAD = 16   # every batched call is padded to this many states: one compile per function

  def __init__(self, robot: str):
    self.robot = robot
    self.env = E.make(robot)
    self.params = self.env.default_params
    self.mj = self.env.model.mj
    env, params = self.env, self.params
    m = env.model
    # [n_feet] each foot's flag distance (m), the largest of its geoms' (env/model.py)
    self.flag_dist = np.array([float(np.max(m.geom_flag_dist[m.foot_of_geom[:, i]], initial=0.0))
                               for i in range(m.foot_of_geom.shape[1])])

    def _make(qpos, qvel, iz, feet, bxy):
      return make_state(env, params, qpos, qvel, iz, feet, bxy)

    def _judge(qpos1, qpos1_lag, qvel1, iz, feet0, bxy0, action):
      # data as the last mjx.step leaves it: poses (and contacts) computed at the start of the
      # last substep (Bullet's lagged configuration), qpos/qvel the final ones
      s = _make(qpos1_lag, qvel1, iz, feet0, bxy0)
      data = s.data.replace(qpos=jnp.asarray(qpos1, jnp.float32))
      s2 = env.step_from_data(params, s, data, jnp.asarray(action, jnp.float32))
      return dict(obs=s2.obs, terminated=s2.terminated, feet=s2.feet_contact,
                  **{k: s2.info[k] for k in R.TERMS})

    def _step1(s, a):
      s = env.step_state(params, s, a)
      return s, dict(qpos=s.data.qpos, qvel=s.data.qvel, obs=s.obs, reward=s.reward,
                     terminated=s.terminated, feet=s.feet_contact,
                     **{k: s.info[k] for k in R.TERMS})

    def _joint_points(qpos, qvel):
      # the joint_positions feature (each actuated joint's anchor minus the torso COM) at a
      # fully refreshed (qpos, qvel): the port's own feature function on un-lagged data
      d = env.refreshed_data(qpos, qvel)
      return env.joint_xyz(d, env.readings(d).torso_xyz).reshape(-1, 3)

    self.joint_points = jax.jit(jax.vmap(_joint_points))
    self.judge_fn = jax.vmap(_judge)   # jitted with the lag model's (checks/transitions.py)
    self.reset_batch = jax.jit(jax.vmap(lambda k: env.reset_state(params, k)))
    self.make_batch = jax.jit(jax.vmap(_make))
    self.step_batch = jax.jit(jax.vmap(_step1))

  def step(self, qpos, qvel, iz, feet, bxy, actions):
    """The port's real step_state from each state over its action sequence [B, T, n]; returns
    a dict of [B, T, ...] arrays. Python loop over T on one compiled, padded, batched step."""
    n = qpos.shape[0]
    if n > self.PAD:
      parts = [self.step(*(x[i:i + self.PAD] for x in (qpos, qvel, iz, feet, bxy, actions)))
               for i in range(0, n, self.PAD)]
      return {k: np.concatenate([p_[k] for p_ in parts]) for k in parts[0]}

    def pad(x):
      return np.concatenate([x, np.repeat(x[:1], self.PAD - n, axis=0)])

    s = self.make_batch(*(pad(np.asarray(x)) for x in (qpos, qvel, iz, feet, bxy)))
    acts = pad(np.asarray(actions, np.float32))
    outs = []
    for t in range(acts.shape[1]):
      s, o = self.step_batch(s, acts[:, t])
      outs.append(jax.device_get(o))
    return {k: np.stack([o[k] for o in outs], axis=1)[:n] for k in outs[0]}

  # ---- numpy-side helpers ----
  def batch(self, states):
    """Stacks Bullet states into the port's batched inputs (qpos, qvel, iz, feet, body_xy)."""
    qs = [to_mujoco(self.robot, s) for s in states]
    qpos = np.stack([q for q, _ in qs]).astype(np.float32)
    qvel = np.stack([v for _, v in qs]).astype(np.float32)
    iz = np.array([s.initial_z for s in states], np.float32)
    feet = np.stack([s.feet_contact for s in states]).astype(np.float32)
    bxy = np.stack([s.body_xyz[:2] for s in states]).astype(np.float32)
    return qpos, qvel, iz, feet, bxy

  def to_bullet(self, qpos, qvel, like=None):
    return from_mujoco(self.robot, np.asarray(qpos, np.float64), np.asarray(qvel, np.float64),
                       like)


@functools.cache
def get_port(robot: str) -> Port:
  """The robot's Port, built once per process."""
  return Port(robot)


# ---------------------------------------------------------------------------------------------
# The originals' one-substep lag of link poses.
#
# PyBullet's getLinkState (without computeForwardKinematics) returns the link world transforms
# cached at the START of the last physics substep, i.e. forward kinematics of
# (q - h qd, base_pos - h v, exp(-h w) base_orn) with h = 0.0165/4, while getJointState,
# getBasePositionAndOrientation and getBaseVelocity are current; with computeLinkVelocity the link
# velocity is the current one rotated by R_lagged R_current^T. The originals' calc_state reads the
# torso of the planar robots, and every part of body_xyz except a floating base, that way.


def lagged_state(state, h: float, floating: bool):
  """The Bullet state whose forward kinematics the originals' link reads show (see above)."""
  lag = state.copy()
  lag.q = state.q - h * state.qd
  if floating:
    lag.base_pos = state.base_pos - h * state.base_lin
    lag.base_orn = (Rotation.from_rotvec(-h * state.base_ang) * Rotation.from_quat(state.base_orn)
                    ).as_quat()
  return lag


class LaggedReadings:
  """The port's pure observation and reward functions fed with Bullet's lagged link reads.

  An independent recomputation of what ``step_from_data`` computes from the data the last
  ``mjx.step`` leaves (link poses at the start of that substep, the planar torso velocity rotated
  by R_lag R_cur^T): used to show that the lag is the only observation difference.
  """

  def __init__(self, port: Port, floating: bool):
    env, params = port.env, port.params
    m = env.model
    names = [mujoco.mj_id2name(port.mj, mujoco.mjtObj.mjOBJ_SITE, int(i)) for i in m.part_sites]
    cur_site = np.array([floating and n == "part:torso" for n in names])
    spec = env.spec

    def readings(qpos, qpos_lag, qvel, iz, feet):
      dc = env.refreshed_data(qpos, qvel)
      dl = env.refreshed_data(qpos_lag, qvel, collide=True)
      src = dc if floating else dl
      torso_xyz = src.xipos[m.torso]
      rpy = OB.euler_from_matrix(src.ximat[m.torso])
      v = OB.point_velocity(dc.cvel[m.torso], dc.subtree_com[m.torso_root], dc.xipos[m.torso])
      if not floating:
        v = dl.ximat[m.torso] @ (dc.ximat[m.torso].T @ v)
      sites = jnp.where(jnp.asarray(cur_site)[:, None], dc.site_xpos[m.part_sites],
                        dl.site_xpos[m.part_sites])
      body_xy = jnp.mean(sites[:, :2], axis=0)
      joints, pos_scaled, speed = OB.joint_features(
          qpos[m.act_qpos], qvel[m.act_dof] / m.act_axis_norm, m.act_lo, m.act_hi)
      more = OB.base_features(torso_xyz[2], iz, body_xy, rpy, v)
      obs = OB.assemble(more, joints, feet if env.config.contacts else None)
      return obs, rpy, body_xy, pos_scaled, speed, env.feet_contact(dl)

    def judge(qpos1, qpos1_lag, qvel1, iz, feet0, bxy0, action):
      obs, rpy, body_xy, pos_scaled, speed, feet1 = readings(qpos1, qpos1_lag, qvel1, iz, feet0)
      z = obs[0] + iz
      alive_ok = R.is_alive(spec, z, rpy[1], feet0)
      terms = dict(zip(R.TERMS, (
          jnp.where(alive_ok, params.survival_bonus, -1.0),
          R.progress(bxy0, body_xy, env.control_dt),
          R.electricity(action, speed, spec.cost_scale),
          R.joints_at_limit(pos_scaled),
          jnp.zeros(()))))
      fell = ~alive_ok if spec.terminates else jnp.asarray(False)
      return dict(obs=obs, terminated=fell.astype(jnp.float32), feet=feet1, body_xy=body_xy,
                  **terms)

    self.judge_fn = jax.vmap(judge)
