"""The MJX port evaluated on states that came from PyBullet.

``PortProbe(robot)`` jits, once, batched (vmapped) versions of:

* ``make_state``: an ``EnvState`` built from (qpos, qvel) and the original's bookkeeping
  (initial_z, the lagged feet flags, body_xy), the way ``env.reset_state`` builds one: positions
  and velocities refreshed with the env's own ``_refresh``, plus ``mjx.collision`` so that the
  port's contact flags can be read at that state;
* ``judge``: the port's OWN ``step_state`` with the physics replaced by the identity, run on a
  state whose data is the recorded NEXT state (qpos/qvel final, poses and contacts computed at
  the configuration of the start of the last substep, exactly as ``mjx.step`` leaves its data)
  and whose bookkeeping is the PREVIOUS state's. It
  returns exactly what ``step_state`` would return after physics that landed on the recorded next
  state: observation, the five reward terms, terminated, and the new feet flags, so reward and
  termination are checked as functions of (state, action, next state) with no physics involved;
* ``step``: the port's real ``step_state`` (n steps, the same action sequence for each).
"""
from __future__ import annotations

import copy
import functools

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

import envdesign_jax as E
from envdesign_jax import reward as R
from envdesign_jax.bullet.convert import from_mujoco, to_mujoco


def make_state(env, params, qpos, qvel, initial_z, feet_contact, body_xy, key=None):
  """An EnvState for (qpos, qvel) with the given bookkeeping (mirrors ``reset_state``)."""
  del params
  key = jax.random.PRNGKey(0) if key is None else key
  d = env._data0.replace(qpos=jnp.asarray(qpos, jnp.float32),
                         qvel=jnp.asarray(qvel, jnp.float32))
  d = env._refresh(d)
  d = mjx.collision(env.model.mx, d)
  readings = env._kinematic_readings(d)
  zero = jnp.zeros((), jnp.float32)
  feet_contact = jnp.asarray(feet_contact, jnp.float32)
  initial_z = jnp.asarray(initial_z, jnp.float32)
  info = {k: zero for k in R.TERMS}
  info["nonfinite_action"] = zero
  return E.EnvState(data=d, obs=env._observe(readings, initial_z, feet_contact), reward=zero,
                    terminated=zero, truncated=zero, t=jnp.zeros((), jnp.int32),
                    initial_z=initial_z, body_xy=jnp.asarray(body_xy, jnp.float32),
                    feet_contact=feet_contact, key=key, info=info)


class PortProbe:
  """Batched, jitted port functions for one robot (compiled once per batch shape)."""

  def __init__(self, robot: str):
    self.robot = robot
    self.env = E.make(robot)
    self.params = self.env.default_params
    self.mj = self.env.model.mj
    frozen = copy.copy(self.env)
    frozen._physics = lambda params, d, action: d   # the identity "physics"
    self._frozen = frozen
    env, params = self.env, self.params

    def _make(qpos, qvel, iz, feet, bxy):
      return make_state(env, params, qpos, qvel, iz, feet, bxy)

    def _readings(qpos, qvel, iz, feet, bxy):
      s = _make(qpos, qvel, iz, feet, bxy)
      torso_xyz, rpy, vel, body_xy, *_ = env._kinematic_readings(s.data)
      return dict(obs=s.obs, torso_xyz=torso_xyz, rpy=jnp.stack(rpy), vel=vel, body_xy=body_xy,
                  feet=env._feet_contact(s.data))

    def _judge(qpos1, qpos1_lag, qvel1, iz, feet0, bxy0, action):
      # data as the last mjx.step leaves it: poses (and contacts) computed at the start of the
      # last substep (Bullet's lagged configuration), qpos/qvel the final ones
      s = _make(qpos1_lag, qvel1, iz, feet0, bxy0)
      s = s.replace(data=s.data.replace(qpos=jnp.asarray(qpos1, jnp.float32)))
      s2 = frozen.step_state(params, s, action)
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
      d = env._refresh(env._data0.replace(qpos=jnp.asarray(qpos, jnp.float32),
                                          qvel=jnp.asarray(qvel, jnp.float32)))
      return env._joint_xyz(d, env._kinematic_readings(d)[0]).reshape(-1, 3)

    self.readings = jax.jit(jax.vmap(_readings))
    self.joint_points = jax.jit(jax.vmap(_joint_points))
    self.judge_fn = jax.vmap(_judge)
    self.judge = jax.jit(self.judge_fn)
    self._make_b = jax.jit(jax.vmap(_make))
    self._step1 = jax.jit(jax.vmap(_step1))

  PAD = 16   # every batched call is padded to this many states: one compile per function

  def step(self, qpos, qvel, iz, feet, bxy, actions):
    """The port's real step_state from each state over its action sequence [B, T, n]; returns
    a dict of [B, T, ...] arrays. Python loop over T on one compiled, padded, batched step."""
    n = qpos.shape[0]
    if n > self.PAD:
      parts = [self.step(*(x[i:i + self.PAD] for x in (qpos, qvel, iz, feet, bxy, actions)))
               for i in range(0, n, self.PAD)]
      return {k: np.concatenate([p_[k] for p_ in parts]) for k in parts[0]}
    pad = lambda x: np.concatenate([x, np.repeat(x[:1], self.PAD - n, axis=0)])
    s = self._make_b(*(pad(np.asarray(x)) for x in (qpos, qvel, iz, feet, bxy)))
    acts = pad(np.asarray(actions, np.float32))
    outs = []
    for t in range(acts.shape[1]):
      s, o = self._step1(s, acts[:, t])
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


@functools.lru_cache(maxsize=None)
def probe(robot: str) -> PortProbe:
  return PortProbe(robot)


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
  from scipy.spatial.transform import Rotation
  lag = state.copy()
  lag.q = state.q - h * state.qd
  if floating:
    lag.base_pos = state.base_pos - h * state.base_lin
    lag.base_orn = (Rotation.from_rotvec(-h * state.base_ang) * Rotation.from_quat(state.base_orn)
                    ).as_quat()
  return lag


class LaggedReadings:
  """The port's observation and reward functions fed with Bullet's lagged link reads.

  This is what ``step_state`` computes once it reads link poses from the configuration at the
  start of the last substep (e.g. the un-refreshed data of the last ``mjx.step``) and rotates the
  torso velocity by R_lag R_cur^T; used to show that the lag is the only observation difference.
  """

  def __init__(self, pr: PortProbe, floating: bool):
    from envdesign_jax import observation as OB
    env, params = pr.env, pr.params
    m = env.model
    names = [mjx_name(pr.mj, i) for i in m.part_sites]
    cur_site = np.array([floating and n == "part:torso" for n in names])
    spec = env.spec

    def readings(qpos, qpos_lag, qvel, iz, feet):
      d0 = env._data0
      dc = env._refresh(d0.replace(qpos=qpos, qvel=qvel))
      dl = env._refresh(d0.replace(qpos=qpos_lag, qvel=qvel))
      dl = mjx.collision(m.mx, dl)
      src = dc if floating else dl
      torso_xyz = src.xipos[m.torso]
      rpy = OB.euler_from_matrix(src.ximat[m.torso])
      v = OB.point_velocity(dc.cvel[m.torso], dc.subtree_com[m.torso_root], dc.xipos[m.torso])
      if not floating:
        v = dl.ximat[m.torso] @ (dc.ximat[m.torso].T @ v)
      sites = jnp.where(jnp.asarray(cur_site)[:, None], dc.site_xpos[m.part_sites],
                        dl.site_xpos[m.part_sites])
      body_xy = jnp.mean(sites[:, :2], axis=0)
      joints, pos_scaled, speed = OB.joint_features(qpos[m.act_qpos], qvel[m.act_dof] / m.act_axis_norm,
                                                    m.act_lo, m.act_hi)
      more = OB.base_features(torso_xyz[2], iz, body_xy, rpy, v)
      obs = OB.assemble(more, joints, feet if env.config.contacts else None)
      return obs, rpy, body_xy, pos_scaled, speed, env._feet_contact(dl)

    def judge(qpos1, qpos1_lag, qvel1, iz, feet0, bxy0, action):
      obs, rpy, body_xy, pos_scaled, speed, feet1 = readings(qpos1, qpos1_lag, qvel1, iz, feet0)
      z = obs[0] + iz
      alive_ok = R.is_alive(spec, z, rpy[1], feet0)
      terms = {
          "alive": jnp.where(alive_ok, params.survival_bonus, -1.0),
          "progress": R.progress(bxy0, body_xy, env.control_dt),
          "electricity": R.electricity(action, speed, spec.cost_scale),
          "joints_at_limit": R.joints_at_limit(pos_scaled),
          "feet_collision": jnp.zeros(()),
      }
      fell = ~alive_ok if spec.terminates else jnp.asarray(False)
      return dict(obs=obs, terminated=fell.astype(jnp.float32), feet=feet1, body_xy=body_xy,
                  **terms)

    self.judge_fn = jax.vmap(judge)
    self.judge = jax.jit(self.judge_fn)


def mjx_name(mj, site_id):
  import mujoco
  return mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_SITE, int(site_id))
