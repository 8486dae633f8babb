"""The pure-function locomotion env on MJX, and a brax ``Env`` face over it.

Core (pure, jittable, vmappable over params, states and keys)::

    env = make("hopper", kappa=0.5)
    s = env.reset_state(params, key)          # EnvState
    s = env.step_state(params, s, action)     # one env step = ``substeps`` physics steps
    s, tr = env.autoreset_step(params, s, a)  # tr: the true transition; s reset where it ended

brax face: ``env.reset(rng)`` / ``env.step(state, action)`` on ``brax.envs.base.State`` with the
env's own ``env.params``; ``done`` is 1 at any ending and ``info['truncation']`` marks the time
limit, brax's convention, so brax's own trainers and wrappers run on it unchanged.
"""
from __future__ import annotations

import dataclasses
import functools
from typing import Any

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from brax.envs import base as brax_base
from flax import struct
from mujoco import mjx

from envdesign_jax import control, observation, reward
from envdesign_jax.factors import EnvConfig, EnvParams, make_params
from envdesign_jax.robots import RobotSpec, get_robot

# A contact counts as touching when MuJoCo's signed distance is below this (m).
CONTACT_DIST = 0.0


@struct.dataclass
class EnvState:
  """Everything an episode carries between env steps.

  data: the MJX physics state; obs [obs_size]; reward []; terminated / truncated [] (0 or 1,
  a natural ending / the time limit); t [] env steps so far; initial_z []; body_xy [2] (the
  originals' mean part x, y, for the progress potential); feet_contact [n_feet] (refreshed after
  the observation, so the next observation sees this step's flags: the originals' one-step lag);
  key: for the next reset; info: the reward terms and flags of the last step.
  """

  data: mjx.Data
  obs: jax.Array
  reward: jax.Array
  terminated: jax.Array
  truncated: jax.Array
  t: jax.Array
  initial_z: jax.Array
  body_xy: jax.Array
  feet_contact: jax.Array
  key: jax.Array
  info: dict[str, jax.Array]


@struct.dataclass
class Transition:
  """What a training loop stores: the TRUE next observation (before any auto-reset)."""

  obs: jax.Array
  reward: jax.Array
  terminated: jax.Array
  truncated: jax.Array
  info: dict[str, jax.Array]


@dataclasses.dataclass(frozen=True)
class _Model:
  """The compiled MuJoCo/MJX model of one robot and the index arrays read off it (built once)."""

  mj: Any
  mx: Any
  torso: int
  torso_root: int
  part_sites: np.ndarray
  act_jnt: np.ndarray
  act_qpos: np.ndarray
  act_dof: np.ndarray
  act_lo: np.ndarray
  act_hi: np.ndarray
  gear: np.ndarray
  floor_geom: int
  foot_of_geom: np.ndarray      # [ngeom, n_feet] bool
  body_mass: np.ndarray
  body_inertia: np.ndarray
  body_root: np.ndarray
  dt: float
  floating: bool                # torso on a free joint (Ant, Humanoid): its pose is read current
  torso_part: int               # index of part:torso among part_sites (-1 if none)
  act_axis_norm: np.ndarray     # [nu] |MJCF axis| of each actuated joint (Bullet's dynamics)
  dof_axis_norm: np.ndarray     # [nv] the same per dof (1 for free/slide and unit axes)


@functools.lru_cache(maxsize=None)
def load_model(robot: str) -> _Model:
  """Loads ``assets/<robot>.xml`` into MuJoCo and MJX once per process."""
  spec = get_robot(robot)
  mj = mujoco.MjModel.from_xml_path(spec.asset_path)
  name = lambda t, i: mujoco.mj_id2name(mj, t, i)
  torso = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, spec.torso)
  sites = [i for i in range(mj.nsite) if (name(mujoco.mjtObj.mjOBJ_SITE, i) or "").startswith("part:")]
  if mj.nu != spec.action_size:
    raise RuntimeError(f"{spec.asset}: {mj.nu} actuators, expected {spec.action_size}")
  jnt = mj.actuator_trnid[:, 0]
  feet = [mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, f) for f in spec.feet]
  if min(feet) < 0 or torso < 0 or not sites:
    raise RuntimeError(f"{spec.asset}: missing torso, feet {spec.feet} or part:* sites")
  foot_of_geom = np.stack([mj.geom_bodyid == b for b in feet], axis=-1)
  dof_axis_norm = np.ones(mj.nv, np.float32)
  for j in range(mj.njnt):
    k = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_NUMERIC, "axis_norm:" + name(mujoco.mjtObj.mjOBJ_JOINT, j))
    if k >= 0:
      dof_axis_norm[mj.jnt_dofadr[j]] = mj.numeric_data[mj.numeric_adr[k]]
  site_names = [name(mujoco.mjtObj.mjOBJ_SITE, i) for i in sites]
  floating = bool(np.any(mj.jnt_type[mj.body_jntadr[torso]:mj.body_jntadr[torso] + mj.body_jntnum[torso]]
                         == mujoco.mjtJoint.mjJNT_FREE)) if mj.body_jntnum[torso] else False
  return _Model(
      mj=mj, mx=mjx.put_model(mj), torso=torso, torso_root=int(mj.body_rootid[torso]),
      part_sites=np.asarray(sites), act_jnt=jnt.copy(), act_qpos=mj.jnt_qposadr[jnt].copy(),
      act_dof=mj.jnt_dofadr[jnt].copy(), act_lo=mj.jnt_range[jnt, 0].astype(np.float32),
      act_hi=mj.jnt_range[jnt, 1].astype(np.float32), gear=mj.actuator_gear[:, 0].copy(),
      floor_geom=mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_GEOM, "floor"),
      foot_of_geom=foot_of_geom, body_mass=mj.body_mass.astype(np.float32),
      body_inertia=mj.body_inertia.astype(np.float32), body_root=mj.body_rootid.copy(),
      dt=float(mj.opt.timestep), floating=floating,
      torso_part=site_names.index("part:torso") if "part:torso" in site_names else -1,
      act_axis_norm=dof_axis_norm[mj.jnt_dofadr[jnt]].copy(), dof_axis_norm=dof_axis_norm)


class LocomotionEnv(brax_base.Env):
  """One of the five PyBullet locomotion envs on MJX; see the module docstring."""

  def __init__(self, config: EnvConfig, params: EnvParams):
    self.config = config
    self.spec: RobotSpec = get_robot(config.robot)
    self.model = load_model(self.spec.name)
    self.params = params
    self.control_dt = self.model.dt * config.substeps
    self._data0 = mjx.make_data(self.model.mx)

  # ---- sizes (brax Env interface) ----
  @property
  def observation_size(self) -> int:
    n = 8 + 2 * self.spec.action_size
    n += 3 * self.spec.action_size if self.config.joint_positions else 0
    n += 2 if self.config.phase else 0
    return n + (len(self.spec.feet) if self.config.contacts else 0)

  @property
  def action_size(self) -> int:
    return self.spec.action_size

  @property
  def backend(self) -> str:
    return "mjx"

  @property
  def default_params(self) -> EnvParams:
    """The params this env was made with (the originals' values unless factors were given)."""
    return self.params

  # ---- readings off MJX data ----
  def _kinematic_readings(self, d, d_lag=None):
    """What the originals read off Bullet: (torso COM, roll/pitch/yaw, torso COM velocity,
    mean part x/y, joint features, scaled joint positions, 0.1 * joint speeds).

    ``d`` is refreshed to the current qpos/qvel; ``d_lag`` is the data as the last mjx.step left
    it, whose poses are those at the start of that substep. Bullet's getLinkState returns link
    poses cached at that same point (one substep late) and the link velocity rotated by
    R_lag R_cur^T; the floating base (getBasePositionAndOrientation/getBaseVelocity) is current.
    """
    m = self.model
    d_lag = d if d_lag is None else d_lag
    vel_cur = observation.point_velocity(d.cvel[m.torso], d.subtree_com[m.torso_root],
                                         d.xipos[m.torso])
    parts = d_lag.site_xpos[m.part_sites, :2]
    if m.floating:
      torso_xyz, rot, vel = d.xipos[m.torso], d.ximat[m.torso], vel_cur
      if m.torso_part >= 0:
        parts = parts.at[m.torso_part].set(d.site_xpos[m.part_sites[m.torso_part], :2])
    else:
      torso_xyz, rot = d_lag.xipos[m.torso], d_lag.ximat[m.torso]
      vel = rot @ (d.ximat[m.torso].T @ vel_cur)
    rpy = observation.euler_from_matrix(rot)
    body_xy = jnp.mean(parts, axis=0)
    q = d.qpos[m.act_qpos]
    qdot = d.qvel[m.act_dof] / m.act_axis_norm   # Bullet's joint speed (see _physics)
    joints, pos_scaled, speed = observation.joint_features(q, qdot, m.act_lo, m.act_hi)
    return torso_xyz, rpy, vel, body_xy, joints, pos_scaled, speed

  def _feet_contact(self, d):
    m = self.model
    c = d._impl.contact
    if c.dist.shape[0] == 0:
      return jnp.zeros((len(self.spec.feet),), jnp.float32)
    touching = c.dist < CONTACT_DIST
    g1, g2 = c.geom1, c.geom2
    with_floor = (g1 == m.floor_geom) | (g2 == m.floor_geom)
    other = jnp.where(g1 == m.floor_geom, g2, g1)
    hit = (touching & with_floor)[:, None] & jnp.asarray(m.foot_of_geom)[other]
    return jnp.any(hit, axis=0).astype(jnp.float32)

  def _joint_xyz(self, d_lag, torso_xyz):
    """[3 * n] world position of each actuated joint (its anchor, where PyBullet puts the joint's
    link frame, read one substep late like every link) minus the torso COM."""
    return (d_lag.xanchor[self.model.act_jnt] - torso_xyz).reshape(-1)

  def _observe(self, readings, initial_z, feet_contact, d_lag=None, t=None, params=None):
    """The observation: the originals' calc_state, contacts optional, then joint positions
    (config.joint_positions, from ``d_lag``, the data the last substep left) and the phase
    (config.phase, of env step ``t``) appended, the phase last (the agent's extra inputs)."""
    torso_xyz, rpy, vel, body_xy, joints = readings[:5]
    more = observation.base_features(torso_xyz[2], initial_z, body_xy, rpy, vel)
    extra = []
    if self.config.joint_positions:
      extra.append(self._joint_xyz(d_lag, torso_xyz))
    if self.config.phase:
      extra.append(observation.phase_features(t, self.control_dt, params.phase_period))
    return observation.assemble(more, joints, feet_contact if self.config.contacts else None,
                                jnp.concatenate(extra) if extra else None)

  def _refresh(self, d):
    """Positions, com frames and velocities for the current qpos/qvel (no collision, no solve)."""
    mx = self.model.mx
    return mjx.com_vel(mx, mjx.com_pos(mx, mjx.kinematics(mx, d)))

  # ---- physics ----
  def _physics(self, params: EnvParams, d, action):
    """``substeps`` mjx.steps under the action; returns the data as the last mjx.step leaves it.

    Axis norm: Bullet's dynamics use a joint's MJCF axis u unnormalised while its kinematics
    rotate by q about u/|u| (Ant ankles |u| = sqrt 2, Humanoid arms). Such a joint moves as if
    its inertia were |u|^2 larger. MuJoCo's joint velocity here is v = |u| qd (the link's true
    angular rate in Bullet's dynamics), the torque on it tau/|u|, and after each substep the
    angle is pulled back so that it advances by h v / |u| = h qd, as Bullet's does.
    """
    m = self.model
    ctrl = control.torque_ctrl(action, params.torque_scale) / m.act_axis_norm
    d, _ = self._substeps(d, lambda d: (ctrl, None))
    return d

  def _substeps(self, d, ctrl_fn):
    """``substeps`` mjx.steps; ``ctrl_fn(d) -> (ctrl, out)`` sets each substep's motors. Each
    substep also applies Bullet's link damping and the axis-norm correction. Returns (data as
    the last mjx.step leaves it, the stacked outs)."""
    m = self.model
    mass, inertia = jnp.asarray(m.body_mass), jnp.asarray(m.body_inertia)
    odd = np.flatnonzero(np.abs(m.act_axis_norm - 1.0) > 1e-9)
    odd_q, odd_v, odd_k = m.act_qpos[odd], m.act_dof[odd], 1.0 - 1.0 / m.act_axis_norm[odd]

    def substep(d, _):
      ctrl, out = ctrl_fn(d)
      xfrc = control.link_damping_xfrc(d.cvel, d.subtree_com[m.body_root], d.xipos, d.ximat,
                                       mass, inertia)
      d = mjx.step(m.mx, d.replace(ctrl=ctrl, xfrc_applied=xfrc))
      if odd.size:
        d = d.replace(qpos=d.qpos.at[odd_q].add(-m.dt * d.qvel[odd_v] * odd_k))
      return d, out

    return jax.lax.scan(substep, d, None, length=self.config.substeps)

  def _pd_physics(self, params: EnvParams, d, action):
    """PD control: ``substeps`` mjx.steps, the torque recomputed at every substep from that
    substep's q and qdot. Returns (data as the last mjx.step leaves it, electricity cost,
    joints-at-limit cost), the costs averaged over the substeps with the torque fraction tau/L
    in place of the action: the same scale as torque control, where the action is tau/L."""
    m = self.model
    target = control.pd_target(action, m.act_lo, m.act_hi)

    def ctrl_fn(d):
      q, qdot = d.qpos[m.act_qpos], d.qvel[m.act_dof] / m.act_axis_norm
      frac = control.pd_torque_fraction(target, q, qdot, params.pd_kp, params.pd_kd,
                                        params.torque_scale)
      _, pos_scaled, speed = observation.joint_features(q, qdot, m.act_lo, m.act_hi)
      costs = jnp.stack([reward.electricity(frac, speed, self.spec.cost_scale),
                         reward.joints_at_limit(pos_scaled)])
      return frac / m.act_axis_norm, costs

    d, costs = self._substeps(d, ctrl_fn)
    costs = jnp.mean(costs, axis=0)
    return d, costs[0], costs[1]

  # ---- the pure core ----
  def reset_state(self, params: EnvParams, key: jax.Array) -> EnvState:
    """A fresh episode: actuated joints ~ U(-init_noise, init_noise), or U(kappa lo, kappa hi)
    when kappa > 0, zero velocities, the root as loaded. Returns an EnvState."""
    m = self.model
    key, sub = jax.random.split(key)
    u = jax.random.uniform(sub, (self.action_size,))
    use_kappa = params.kappa > 0
    lo = jnp.where(use_kappa, params.kappa * m.act_lo, -params.init_noise)
    hi = jnp.where(use_kappa, params.kappa * m.act_hi, params.init_noise)
    qpos = jnp.asarray(m.mj.qpos0, jnp.float32).at[m.act_qpos].set(lo + u * (hi - lo))
    d = self._data0.replace(qpos=qpos, qvel=jnp.zeros_like(self._data0.qvel))
    d = self._refresh(d)
    readings = self._kinematic_readings(d)
    initial_z = (jnp.asarray(self.spec.initial_z, jnp.float32) if self.spec.initial_z is not None
                 else readings[0][2])
    feet = jnp.zeros((len(self.spec.feet),), jnp.float32)
    zero = jnp.zeros((), jnp.float32)
    info = {k: zero for k in reward.TERMS}
    info["nonfinite_action"] = zero
    t0 = jnp.zeros((), jnp.int32)
    return EnvState(data=d, obs=self._observe(readings, initial_z, feet, d, t0, params),
                    reward=zero,
                    terminated=zero, truncated=zero, t=jnp.zeros((), jnp.int32),
                    initial_z=initial_z, body_xy=readings[3], feet_contact=feet, key=key,
                    info=info)

  def step_state(self, params: EnvParams, state: EnvState, action: jax.Array) -> EnvState:
    """One agent step: the action held for ``config.action_repeat`` env steps (rewards and reward
    terms summed; an ending inside the repeat ends it there; ``t`` counts env steps, so the time
    limit stays 1000 env steps). A non-finite action leaves the physics untouched and ends the
    episode (terminated = 1, reward 0, info['nonfinite_action'] = 1): the originals assert on it."""
    action = jnp.asarray(action)
    if action.shape != (self.action_size,):
      raise ValueError(f"{self.spec.name}: action must have shape ({self.action_size},), "
                       f"got {action.shape}")
    action = action.astype(jnp.float32)
    k = self.config.action_repeat
    if k == 1:
      return self._env_step(params, state, action)

    def body(carry, _):
      s, total, ended = carry
      s2 = self._env_step(params, s, action)
      s = jax.tree.map(lambda a, b: jnp.where(ended, a, b), s, s2)
      total = jax.tree.map(lambda t, x: t + jnp.where(ended, 0.0, x), total, s2.info)
      ended = ended | ((s.terminated + s.truncated) > 0)
      return (s, total, ended), None

    zero_info = jax.tree.map(jnp.zeros_like, state.info)
    (s, total, _), _ = jax.lax.scan(body, (state, zero_info, jnp.asarray(False)), None, length=k)
    total["nonfinite_action"] = jnp.minimum(total["nonfinite_action"], 1.0)
    return s.replace(reward=sum(total[t] for t in reward.TERMS).astype(jnp.float32), info=total)

  def _env_step(self, params: EnvParams, state: EnvState, action: jax.Array) -> EnvState:
    """One env step (``substeps`` physics steps) of a checked float32 action."""
    finite = jnp.all(jnp.isfinite(action))
    a = jnp.where(finite, action, 0.0)
    pd = self.config.control == "pd"
    if pd:
      d_lag, pd_elec, pd_limit = self._pd_physics(params, state.data, a)
    else:
      d_lag = self._physics(params, state.data, a)
    d = self._refresh(d_lag)
    readings = self._kinematic_readings(d, d_lag)
    torso_xyz, rpy, _, body_xy, _, pos_scaled, speed = readings
    obs = self._observe(readings, state.initial_z, state.feet_contact, d_lag, state.t + 1, params)

    z = obs[0] + state.initial_z
    alive_ok = reward.is_alive(self.spec, z, rpy[1], state.feet_contact)
    terms = {
        "alive": jnp.where(alive_ok, params.survival_bonus, -1.0),
        "progress": reward.progress(state.body_xy, body_xy, self.control_dt),
        "electricity": pd_elec if pd else reward.electricity(a, speed, self.spec.cost_scale),
        "joints_at_limit": pd_limit if pd else reward.joints_at_limit(pos_scaled),
        "feet_collision": jnp.zeros(()),
    }
    r = sum(terms.values())
    state_finite = jnp.all(jnp.isfinite(obs)) & jnp.all(jnp.isfinite(d.qpos)) & jnp.all(
        jnp.isfinite(d.qvel))
    fell = jnp.logical_not(alive_ok) if self.spec.terminates else jnp.asarray(False)
    terminated = fell | ~state_finite | ~finite
    t = state.t + 1
    truncated = (t >= self.config.episode_length) & ~terminated
    feet = self._feet_contact(d_lag)

    new = EnvState(data=d, obs=obs, reward=r.astype(jnp.float32),
                   terminated=terminated.astype(jnp.float32),
                   truncated=truncated.astype(jnp.float32), t=t, initial_z=state.initial_z,
                   body_xy=body_xy, feet_contact=feet, key=state.key,
                   info={**{k: v.astype(jnp.float32) for k, v in terms.items()},
                         "nonfinite_action": (~finite).astype(jnp.float32)})
    bad = state.replace(reward=jnp.zeros(()), terminated=jnp.ones(()), truncated=jnp.zeros(()),
                        t=t, info={**{k: jnp.zeros(()) for k in reward.TERMS},
                                   "nonfinite_action": jnp.ones(())})
    return jax.tree.map(lambda x, y: jnp.where(finite, x, y), new, bad)

  def autoreset_step(self, params: EnvParams, state: EnvState, action: jax.Array):
    """step_state, then a fresh episode where this one ended. Returns (next_state, Transition);
    the Transition holds the true next observation, next_state the one to act from."""
    s = self.step_state(params, state, action)
    tr = Transition(obs=s.obs, reward=s.reward, terminated=s.terminated, truncated=s.truncated,
                    info=s.info)
    done = (s.terminated + s.truncated) > 0
    fresh = self.reset_state(params, s.key)
    nxt = jax.tree.map(lambda a, b: jnp.where(done, a, b), fresh, s)
    return nxt, tr

  # ---- brax Env interface ----
  def reset(self, rng: jax.Array) -> brax_base.State:
    s = self.reset_state(self.params, rng)
    return brax_base.State(pipeline_state=s, obs=s.obs, reward=s.reward, done=s.terminated,
                           metrics=dict(s.info), info={"truncation": s.truncated})

  def step(self, state: brax_base.State, action: jax.Array) -> brax_base.State:
    s = self.step_state(self.params, state.pipeline_state, action)
    info = dict(state.info)
    info["truncation"] = s.truncated
    return state.replace(pipeline_state=s, obs=s.obs, reward=s.reward,
                         done=jnp.maximum(s.terminated, s.truncated),
                         metrics={**state.metrics, **s.info}, info=info)


_CONFIG_FIELDS = {f.name for f in dataclasses.fields(EnvConfig)} - {"robot"}
_PARAM_FIELDS = {f.name for f in dataclasses.fields(EnvParams)}


def make(robot: str, **factors) -> LocomotionEnv:
  """The env of ``robot`` (hopper, walker2d, halfcheetah, ant, humanoid) with factor values.

  Static options (EnvConfig): episode_length, contacts, joint_positions, phase, control,
  substeps, action_repeat.
  Traced options (EnvParams): torque_scale, init_noise, kappa, survival_bonus (default: the
  robot's own alive value, 2 for Humanoid, else 1). Unknown names raise a ValueError.
  """
  spec = get_robot(robot)
  unknown = set(factors) - _CONFIG_FIELDS - _PARAM_FIELDS
  if unknown:
    raise ValueError(f"unknown env option(s) {sorted(unknown)}; static options: "
                     f"{sorted(_CONFIG_FIELDS)}, traced factors: {sorted(_PARAM_FIELDS)}")
  cfg = EnvConfig(robot=spec.name, **{k: v for k, v in factors.items() if k in _CONFIG_FIELDS})
  pvals = {"survival_bonus": spec.alive_value}
  pvals.update({k: v for k, v in factors.items() if k in _PARAM_FIELDS})
  return LocomotionEnv(cfg, make_params(**pvals))
