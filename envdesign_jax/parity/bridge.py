"""Drives the ORIGINAL PyBullet locomotion envs from the installed ``pybullet`` wheel.

Nothing here copies the originals: ``load_original`` imports ``pybullet_envs.gym_locomotion_envs``
from the wheel (skipping the package ``__init__``, which fails with gym 0.26) and instantiates the
original class. The functions below only read and write the Bullet state of that env, in
PyBullet's own conventions:

* joint positions / speeds of every non-fixed joint (``getJointState``), including Hopper's,
  Walker2D's and HalfCheetah's planar ``ignore*`` root joints;
* the base pose and velocity (``getBasePositionAndOrientation``: the base's centre-of-mass frame,
  quaternion xyzw; ``getBaseVelocity``: COM linear velocity and angular velocity, both world
  frame). For the planar robots the base is fixed (all zeros) and carried along unchanged;
* the original's bookkeeping that the next ``step`` reads: ``robot.initial_z``,
  ``robot.feet_contact`` (the lagged flags), ``env.potential`` and ``robot.body_xyz``.
"""
from __future__ import annotations

import contextlib
import dataclasses
import importlib
import importlib.util
import io
import os
import sys
import types
import warnings

import numpy as np

from envdesign_jax.robots import ROBOTS as SPECS
from envdesign_jax.robots import get_robot

ROBOTS = tuple(SPECS)
FIXED = 4  # pybullet.JOINT_FIXED


def original_module():
  """``pybullet_envs.gym_locomotion_envs`` from the wheel, without running the package __init__
  (which fails with gym 0.26): a module object for ``pybullet_envs`` with ``__path__`` set, and the
  package folder on ``sys.path`` for its ``from robot_locomotors import ...``."""
  if "pybullet_envs.gym_locomotion_envs" in sys.modules:
    return sys.modules["pybullet_envs.gym_locomotion_envs"]
  spec = importlib.util.find_spec("pybullet_data")
  if spec is None:
    raise ImportError("pybullet is not installed (pip install 'envdesign_jax[parity]')")
  folder = os.path.normpath(os.path.join(os.path.dirname(spec.origin), "..", "pybullet_envs"))
  if "pybullet_envs" not in sys.modules:
    mod = types.ModuleType("pybullet_envs")
    mod.__path__ = [folder]
    sys.modules["pybullet_envs"] = mod
  if folder not in sys.path:
    sys.path.insert(0, folder)   # gym_locomotion_envs does ``from robot_locomotors import ...``
  with warnings.catch_warnings(), contextlib.redirect_stderr(io.StringIO()):
    warnings.simplefilter("ignore")
    return importlib.import_module("pybullet_envs.gym_locomotion_envs")


def data_path() -> str:
  """The folder of ``pybullet_data`` (the originals' MJCF files are under ``mjcf/`` in it)."""
  original_module()
  return importlib.import_module("pybullet_data").getDataPath()


def load_original(robot: str, seed: int | None = 0):
  """The original ``<Robot>BulletEnv`` of ``robot``, seeded and reset once (DIRECT mode)."""
  spec = get_robot(robot)
  robot = spec.name
  cls = getattr(original_module(), spec.bullet_class)
  with contextlib.redirect_stdout(io.StringIO()):
    env = cls()
    env.seed(seed)
    env.reset()
  env.robot_key = robot
  return env


# ---------------------------------------------------------------------------------------------
# structure of the loaded multibody


@dataclasses.dataclass(frozen=True)
class Layout:
  body: int                 # the robot's multibody id
  floating: bool            # floating base (Ant, Humanoid) or fixed base + ignore* joints
  joints: tuple[int, ...]   # every non-fixed joint index, in Bullet order
  names: tuple[str, ...]    # their names
  actuated: tuple[int, ...]  # positions of ordered_joints inside ``joints``


def layout(env) -> Layout:
  p, r = env._p, env.robot
  body = r.objects[0]
  joints, names = [], []
  for j in range(p.getNumJoints(body)):
    info = p.getJointInfo(body, j)
    if info[2] != FIXED:
      joints.append(j)
      names.append(info[1].decode())
  floating = p.getDynamicsInfo(body, -1)[0] > 0 or not any(n.startswith("ignore") for n in names)
  act = tuple(joints.index(j.jointIndex) for j in r.ordered_joints)
  return Layout(body, floating, tuple(joints), tuple(names), act)


@dataclasses.dataclass
class BulletState:
  """One state of an original env, in PyBullet's conventions (numpy float64)."""

  base_pos: np.ndarray        # [3] base COM position (world)
  base_orn: np.ndarray        # [4] base COM-frame orientation, xyzw
  base_lin: np.ndarray        # [3] base COM linear velocity (world)
  base_ang: np.ndarray        # [3] base angular velocity (world)
  q: np.ndarray               # [nj] every non-fixed joint, Bullet joint order
  qd: np.ndarray              # [nj]
  initial_z: float | None
  feet_contact: np.ndarray    # [n_feet] the lagged flags the next observation shows
  potential: float
  body_xyz: np.ndarray        # [3]

  def copy(self) -> BulletState:
    return dataclasses.replace(self, **{f.name: (np.array(getattr(self, f.name))
                                                 if isinstance(getattr(self, f.name), np.ndarray)
                                                 else getattr(self, f.name))
                                        for f in dataclasses.fields(self)})


def get_state(env) -> BulletState:
  p, r, lay = env._p, env.robot, layout(env)
  pos, orn = p.getBasePositionAndOrientation(lay.body)
  lin, ang = p.getBaseVelocity(lay.body)
  js = p.getJointStates(lay.body, list(lay.joints))
  return BulletState(
      base_pos=np.array(pos), base_orn=np.array(orn), base_lin=np.array(lin),
      base_ang=np.array(ang), q=np.array([s[0] for s in js]), qd=np.array([s[1] for s in js]),
      initial_z=None if r.initial_z is None else float(r.initial_z),
      feet_contact=np.array(r.feet_contact, dtype=np.float64),
      potential=float(getattr(env, "potential", 0.0)),
      body_xyz=np.array(r.body_xyz, dtype=np.float64))


def set_state(env, state: BulletState, bookkeeping: bool = True) -> None:
  """Writes ``state`` into the original env (joint motors stay disabled, as the originals keep
  them); with ``bookkeeping`` also initial_z, the lagged feet flags, the potential and body_xyz."""
  p, r, lay = env._p, env.robot, layout(env)
  if lay.floating:
    p.resetBasePositionAndOrientation(lay.body, list(state.base_pos), list(state.base_orn))
    p.resetBaseVelocity(lay.body, list(state.base_lin), list(state.base_ang))
  for j, q, qd in zip(lay.joints, state.q, state.qd):
    p.resetJointState(lay.body, j, float(q), float(qd))
  if bookkeeping:
    r.initial_z = state.initial_z
    r.feet_contact = np.array(state.feet_contact, dtype=np.float32)
    env.potential = state.potential
    r.body_xyz = tuple(state.body_xyz)


def bullet_torque_limits(env) -> list[float]:
  """Each actuated joint's max torque power x power_coef (N m), in ordered_joints order, as the
  original computes it (the Humanoid keeps its per-motor powers in ``motor_power``)."""
  r = env.robot
  if hasattr(r, "motor_power"):
    if list(r.motor_names) != [j.joint_name for j in r.ordered_joints]:
      raise RuntimeError("humanoid motor_names differ from ordered_joints")
    return [r.power * pw for pw in r.motor_power]
  return [r.power * j.power_coef for j in r.ordered_joints]


def zero_state(env) -> BulletState:
  """The current state with every joint at 0, every speed 0 and a floating base at its loaded
  pose (the configuration the assets are built at)."""
  s = get_state(env)
  s.q[:] = 0.0
  s.qd[:] = 0.0
  s.base_lin[:] = 0.0
  s.base_ang[:] = 0.0
  if layout(env).floating:
    s.base_pos = np.array(env.robot.robot_body.initialPosition)
    s.base_orn = np.array(env.robot.robot_body.initialOrientation)
  return s


def joint_points(env) -> np.ndarray:
  """[n_actuated, 3]: where PyBullet puts each actuated joint (the world position of its child
  link's frame) minus the torso COM, by fresh forward kinematics of the current state: the points
  the joint_positions state feature describes."""
  p, r, lay = env._p, env.robot, layout(env)
  torso = r.robot_body.bodyPartIndex
  com = (p.getBasePositionAndOrientation(lay.body)[0] if torso == -1 else
         p.getLinkState(lay.body, torso, computeForwardKinematics=1)[0])
  pts = [p.getLinkState(lay.body, j.jointIndex, computeForwardKinematics=1)[4]
         for j in r.ordered_joints]
  return np.asarray(pts, np.float64) - np.asarray(com, np.float64)


def step(env, action):
  """The original ``env.step`` (stdout silenced). Returns obs, reward, done, rewards list."""
  with contextlib.redirect_stdout(io.StringIO()):
    obs, rew, done, _ = env.step(np.asarray(action, dtype=np.float32))
  return np.asarray(obs, np.float64), float(rew), bool(done), list(env.rewards)


def reset(env):
  with contextlib.redirect_stdout(io.StringIO()):
    return np.asarray(env.reset(), np.float64)


def foot_floor_distance(env) -> np.ndarray:
  """Signed closest distance (m) of each foot link to the floor; +0.1 when farther than that."""
  p, r = env._p, env.robot
  floor = r.parts["floor"]
  out = []
  for f in r.feet:
    pts = p.getClosestPoints(f.bodies[f.bodyIndex], floor.bodies[floor.bodyIndex], 0.1,
                             f.bodyPartIndex, -1)
    out.append(min([c[8] for c in pts], default=0.1))
  return np.array(out)


def limit_push_speed(env, joint: str, violation: float) -> tuple[float, float]:
  """(joint speed, violation / h) after one zero-torque substep (h = control dt / 4) of the
  original's robot in the air (raised 2 m), every other joint at 0 or, where 0 is outside its
  range, at the nearest limit, and ``joint`` ``violation`` rad beyond its upper limit (< 0:
  below its lower limit). Bullet's joint-limit rule (PARITY.md note H) is their ratio. The env's
  timestep is restored after."""
  p, lay = env._p, layout(env)
  j = lay.names.index(joint)
  s = zero_state(env)
  for i, ji in enumerate(lay.joints):
    lo, hi = p.getJointInfo(lay.body, ji)[8:10]
    if lo <= hi:                                   # limited (Bullet marks none as lo > hi)
      s.q[i] = min(max(0.0, lo), hi)
  lo, hi = p.getJointInfo(lay.body, lay.joints[j])[8:10]
  if lay.floating:
    s.base_pos = s.base_pos + np.array([0.0, 0.0, 2.0])
  else:
    s.q[1] += 2.0                                  # the planar robots' root z slider
  s.q[j] = hi + violation if violation > 0 else lo + violation
  set_state(env, s)
  env.robot.apply_action(np.zeros(len(env.robot.ordered_joints)))
  dt = p.getPhysicsEngineParameters()["fixedTimeStep"]
  p.setPhysicsEngineParameter(fixedTimeStep=dt / 4, numSubSteps=1)
  p.stepSimulation()
  p.setPhysicsEngineParameter(fixedTimeStep=dt, numSubSteps=4)
  return p.getJointState(lay.body, lay.joints[j])[1], -violation / (dt / 4)


@dataclasses.dataclass
class BulletTransition:
  """One recorded step of the original: the state before, the action, the state after."""

  before: BulletState
  action: np.ndarray
  after: BulletState
  obs: np.ndarray            # the original's observation after the step
  rewards: np.ndarray        # [alive, progress, electricity, joints_at_limit, feet_collision]
  done: bool
  foot_dist: np.ndarray      # foot-floor distance after the step (for contact ambiguity)


def record(robot, n_steps: int, seed: int = 0, env=None, action_scale: float = 1.0):
  """``n_steps`` transitions of the original under uniform random actions in [-1, 1]
  (times ``action_scale``), resetting at every done. Returns a list of BulletTransition."""
  env = env if env is not None else load_original(robot, seed)
  env.seed(seed)
  rng = np.random.default_rng(seed)
  reset(env)
  n_act = len(env.robot.ordered_joints)
  out = []
  while len(out) < n_steps:
    before = get_state(env)
    a = (action_scale * rng.uniform(-1.0, 1.0, n_act)).astype(np.float32).astype(np.float64)
    obs, _, done, rewards = step(env, a)
    out.append(BulletTransition(before, a, get_state(env), obs, np.array(rewards), done,
                          foot_floor_distance(env)))
    if done:
      reset(env)
  return out
