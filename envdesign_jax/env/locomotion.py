"""The pure-function locomotion env on MJX (with the brax ``Env`` face mixed in).

Core (pure, jittable, vmappable over params, states and keys)::

    env = make("hopper", kappa=0.5)
    s = env.reset_state(params, key)          # EnvState
    s = env.step_state(params, s, action)     # one agent step = action_repeat env steps
    s, tr = env.autoreset_step(params, s, a)  # tr: the true transition; s reset where it ended

One env step is ``physics`` (``substeps`` mjx.steps under torque or PD control) followed by
``step_from_data`` (readings, observation, reward terms, endings of the data the physics left).
Both are public, with ``refreshed_data`` / ``state_from_data`` / ``readings`` / ``observe``, so
that the parity suite can run the port's own readout on states that came from PyBullet.
"""
from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
from flax import struct
from mujoco import mjx

from envdesign_jax import observation, reward
from envdesign_jax.env import physics, readings
from envdesign_jax.env.brax import BraxFace
from envdesign_jax.env.model import load_model
from envdesign_jax.env.readings import Readings
from envdesign_jax.factors import EnvConfig, EnvParams, make_params
from envdesign_jax.robots import RobotSpec, get_robot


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


class LocomotionEnv(BraxFace):
  """One of the five PyBullet locomotion envs on MJX; see the module docstring."""

  def __init__(self, config: EnvConfig, params: EnvParams):
    self.config = config
    self.spec: RobotSpec = get_robot(config.robot)
    self.model = load_model(self.spec.name)
    self.params = params
    self.action_repeat = config.action_repeat     # env steps per agent step
    self.episode_length = config.episode_length   # the time limit, in env steps
    self.control_dt = self.model.dt * config.substeps
    self._data0 = mjx.make_data(self.model.mx)

  # ---- sizes ----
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
  def contact_slice(self) -> slice | None:
    """Where the foot contact flags are in the observation (None without them): the entries
    that params.contact_flags = 0 zeroes."""
    if not self.config.contacts:
      return None
    start = 8 + 2 * self.spec.action_size
    return slice(start, start + len(self.spec.feet))

  @property
  def default_params(self) -> EnvParams:
    """The params this env was made with (the originals' values unless factors were given)."""
    return self.params

  # ---- readings off MJX data (public: the parity suite evaluates the port with them) ----
  def refreshed_data(self, qpos, qvel, collide: bool = False):
    """MJX data at (qpos, qvel) with poses and velocities computed (and, with ``collide``, the
    contacts), as ``reset_state`` builds it."""
    d = self._data0.replace(qpos=jnp.asarray(qpos, jnp.float32),
                            qvel=jnp.asarray(qvel, jnp.float32))
    d = readings.refresh(self.model, d)
    return mjx.collision(self.model.mx, d) if collide else d

  def readings(self, data, data_lag=None) -> Readings:
    """The kinematic readings of ``data`` with link poses from ``data_lag`` (env/readings.py)."""
    return readings.kinematic_readings(self.model, data, data_lag)

  def feet_contact(self, data) -> jax.Array:
    """[n_feet] floor-contact flags of the contacts in ``data``."""
    return readings.feet_contact(self.model, data)

  def joint_xyz(self, data_lag, torso_xyz) -> jax.Array:
    """[3 n] each actuated joint's anchor minus the torso COM (the joint_positions feature)."""
    return readings.joint_xyz(self.model, data_lag, torso_xyz)

  def observe(self, params: EnvParams, r: Readings, initial_z, feet_contact, data_lag, t):
    """The observation: the originals' calc_state, contacts optional, then joint positions
    (config.joint_positions, from ``data_lag``, the data the last substep left) and the phase
    (config.phase, of env step ``t``) appended, the phase last (the agent's extra inputs)."""
    more = observation.base_features(r.torso_xyz[2], initial_z, r.body_xy, r.rpy, r.torso_vel)
    extra = []
    if self.config.joint_positions:
      extra.append(self.joint_xyz(data_lag, r.torso_xyz))
    if self.config.phase:
      extra.append(observation.phase_features(t, self.control_dt, params.phase_period))
    feet = feet_contact * params.contact_flags if self.config.contacts else None
    return observation.assemble(more, r.joints, feet,
                                jnp.concatenate(extra) if extra else None)

  def state_from_data(self, params: EnvParams, data, key, initial_z=None, feet_contact=None,
                      body_xy=None) -> EnvState:
    """An episode's first state at ``data`` (refreshed). initial_z, the lagged feet flags and
    body_xy are the env's own at a reset (torso z or the robot's fixed value, zeros, the parts'
    mean) unless given."""
    r = self.readings(data)
    if initial_z is None:
      initial_z = (jnp.asarray(self.spec.initial_z, jnp.float32)
                   if self.spec.initial_z is not None else r.torso_xyz[2])
    initial_z = jnp.asarray(initial_z, jnp.float32)
    feet = (jnp.zeros((len(self.spec.feet),), jnp.float32) if feet_contact is None
            else jnp.asarray(feet_contact, jnp.float32))
    body_xy = r.body_xy if body_xy is None else jnp.asarray(body_xy, jnp.float32)
    zero = jnp.zeros((), jnp.float32)
    info = {k: zero for k in reward.TERMS}
    info["nonfinite_action"] = zero
    t0 = jnp.zeros((), jnp.int32)
    return EnvState(data=data, obs=self.observe(params, r, initial_z, feet, data, t0),
                    reward=zero, terminated=zero, truncated=zero, t=t0, initial_z=initial_z,
                    body_xy=body_xy, feet_contact=feet, key=key, info=info)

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
    d = self.refreshed_data(qpos, jnp.zeros_like(self._data0.qvel))
    return self.state_from_data(params, d, key)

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
    k = self.action_repeat
    if k == 1:
      return self._env_step(params, state, action)

    def body(c, _):
      s, hold = c
      return self.hold_step(params, s, action, hold), None

    (s, hold), _ = jax.lax.scan(body, (state, self.hold_begin(state)), None, length=k)
    return self.hold_end(s, hold)

  # ---- a held action, one env step at a time (step_state's repeat; td3.repeat steps it) ----
  def hold_begin(self, state: EnvState):
    """The carry of an action held from ``state``: (per-term reward totals, ended)."""
    return jax.tree.map(jnp.zeros_like, state.info), jnp.asarray(False)

  def hold_step(self, params: EnvParams, state: EnvState, action, hold):
    """One env step of a held action: an ending inside the hold freezes the state there and
    adds nothing more to the totals. Returns (state, hold)."""
    total, ended = hold
    s2 = self._env_step(params, state, jnp.asarray(action, jnp.float32))
    s = jax.tree.map(lambda a, b: jnp.where(ended, a, b), state, s2)
    total = jax.tree.map(lambda t, x: t + jnp.where(ended, 0.0, x), total, s2.info)
    return s, (total, ended | ((s.terminated + s.truncated) > 0))

  def hold_end(self, state: EnvState, hold) -> EnvState:
    """The state at the hold's end with its reward and reward terms summed over the hold."""
    total = dict(hold[0])
    total["nonfinite_action"] = jnp.minimum(total["nonfinite_action"], 1.0)
    return state.replace(reward=sum(total[t] for t in reward.TERMS).astype(jnp.float32),
                         info=total)

  def physics(self, params: EnvParams, data, action):
    """``substeps`` mjx.steps of a finite action under config.control. Returns (the data as the
    last mjx.step leaves it, costs): costs None for torque control, (electricity,
    joints_at_limit) averaged over the substeps for PD control (env/physics.py)."""
    if self.config.control == "pd":
      d, elec, limit = physics.pd_physics(self.model, self.config.substeps, self.spec.cost_scale,
                                          params, data, action)
      return d, (elec, limit)
    return physics.torque_physics(self.model, self.config.substeps, params, data, action), None

  def step_from_data(self, params: EnvParams, state: EnvState, data, action, costs=None):
    """The env step from ``state`` whose physics left ``data`` (as the last mjx.step leaves it:
    qpos/qvel final, poses and contacts at the start of the last substep) under the finite
    ``action``: observation, reward terms, endings and the new feet flags. ``costs`` are the
    physics' (electricity, joints_at_limit), required under PD control."""
    pd = self.config.control == "pd"
    if pd and costs is None:
      raise ValueError("control='pd': step_from_data needs the costs that physics() returns")
    d = readings.refresh(self.model, data)
    r = self.readings(d, data)
    t = state.t + 1
    obs = self.observe(params, r, state.initial_z, state.feet_contact, data, t)
    z = obs[0] + state.initial_z
    alive_ok = reward.is_alive(self.spec, z, r.rpy[1], state.feet_contact)
    values = (jnp.where(alive_ok, params.survival_bonus, -1.0),
              reward.progress(state.body_xy, r.body_xy, self.control_dt),
              costs[0] if pd else reward.electricity(action, r.joint_speed, self.spec.cost_scale),
              costs[1] if pd else reward.joints_at_limit(r.joint_pos),
              jnp.zeros(()))   # feet_collision: defined but always 0 in the originals
    terms = dict(zip(reward.TERMS, values))
    rew = sum(terms.values())
    state_finite = jnp.all(jnp.isfinite(obs)) & jnp.all(jnp.isfinite(d.qpos)) & jnp.all(
        jnp.isfinite(d.qvel))
    fell = jnp.logical_not(alive_ok) if self.spec.terminates else jnp.asarray(False)
    terminated = fell | ~state_finite
    truncated = (t >= self.episode_length) & ~terminated
    return EnvState(data=d, obs=obs, reward=rew.astype(jnp.float32),
                    terminated=terminated.astype(jnp.float32),
                    truncated=truncated.astype(jnp.float32), t=t, initial_z=state.initial_z,
                    body_xy=r.body_xy, feet_contact=self.feet_contact(data), key=state.key,
                    info={**{k: v.astype(jnp.float32) for k, v in terms.items()},
                          "nonfinite_action": jnp.zeros((), jnp.float32)})

  def _env_step(self, params: EnvParams, state: EnvState, action: jax.Array) -> EnvState:
    """One env step (``substeps`` physics steps) of a checked float32 action. The state is kept
    as it was, the step pays 0 and the episode ends (terminated = 1) when the action is not
    finite (info['nonfinite_action'] = 1), when the step's state or reward would come out
    non-finite (e.g. a finite action of 1e20: its electricity cost overflows), and when the
    state had already ended by a fall (an ended state is frozen, so stepping past an ending
    keeps every value finite)."""
    finite = jnp.all(jnp.isfinite(action))
    a = jnp.where(finite, action, 0.0)
    data, costs = self.physics(params, state.data, a)
    new = self.step_from_data(params, state, data, a, costs)
    sound = jnp.all(jnp.stack([jnp.all(jnp.isfinite(x)) for x in jax.tree.leaves(
        (new.data, new.obs, new.reward, new.info)) if jnp.issubdtype(x.dtype, jnp.floating)]))
    keep = ~finite | ~sound | (state.terminated > 0)
    bad = state.replace(reward=jnp.zeros(()), terminated=jnp.ones(()), truncated=jnp.zeros(()),
                        t=state.t + 1, info={**{k: jnp.zeros(()) for k in reward.TERMS},
                                             "nonfinite_action": (~finite).astype(jnp.float32)})
    return jax.tree.map(lambda x, y: jnp.where(keep, y, x), new, bad)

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


_CONFIG_FIELDS = {f.name for f in dataclasses.fields(EnvConfig)} - {"robot"}
_PARAM_FIELDS = {f.name for f in dataclasses.fields(EnvParams)}


def make(robot: str, **factors) -> LocomotionEnv:
  """The env of ``robot`` (hopper, walker2d, halfcheetah, ant, humanoid) with factor values.

  Static options (EnvConfig): episode_length, contacts, joint_positions, phase, control,
  substeps, action_repeat.
  Traced options (EnvParams): torque_scale, init_noise, kappa, survival_bonus (default: the
  robot's own alive value, 2 for Humanoid, else 1), pd_kp, pd_kd, phase_period, contact_flags.
  Unknown names raise a ValueError.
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
