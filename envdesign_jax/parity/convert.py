"""A state both ways between PyBullet's conventions and the MuJoCo model's (qpos, qvel).

PyBullet (``BulletState``): base COM position, COM-frame quaternion xyzw, COM linear velocity and
angular velocity in the world frame; joint values by joint name.
MuJoCo: a free joint (Ant, Humanoid) holds the torso BODY frame position, quaternion wxyz, the
body-origin linear velocity (world) and the angular velocity in the body frame; hinge and slide
joints hold the same values as Bullet's joints of the same name (planar robots: the ``ignore*``
root joints, with q = 0 the loaded pose in both).

The torso's inertial offset in the MuJoCo model (``body_ipos``, ``body_iquat``) is honoured, so
the conversion is exact whether or not the asset puts the torso body frame at the COM frame.
"""
from __future__ import annotations

import functools

import mujoco
import numpy as np

from envdesign_jax.env import load_model
from envdesign_jax.parity.bridge import BulletState, layout, load_original

FREE, BALL, SLIDE, HINGE = 0, 1, 2, 3


def xyzw_to_wxyz(q):
  """PyBullet's quaternion order (x, y, z, w) to MuJoCo's (w, x, y, z)."""
  return np.array([q[3], q[0], q[1], q[2]], dtype=float)


def quat_xyzw_to_mat(q, normalize: bool = False):
  """3x3 rotation of a quaternion in PyBullet's order (x, y, z, w), taken as unit unless
  ``normalize`` (PyBullet's link quaternions are unit only to ~1e-10: the asset build divides
  by the norm, the parity checks do not)."""
  if normalize:
    wxyz = xyzw_to_wxyz(q)
    w, x, y, z = wxyz / np.linalg.norm(wxyz)
  else:
    x, y, z, w = q
  return np.array([
      [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def mat_to_quat_wxyz(m):
  """MuJoCo's quaternion (w, x, y, z) of a 3x3 rotation (mju_mat2Quat)."""
  q = np.zeros(4)
  mujoco.mju_mat2Quat(q, np.asarray(m, np.float64).reshape(-1))
  return q


def quat_wxyz_to_mat(q):
  """3x3 rotation of a quaternion in MuJoCo's order (mju_quat2Mat)."""
  m = np.zeros(9)
  mujoco.mju_quat2Mat(m, np.asarray(q, np.float64))
  return m.reshape(3, 3)


@functools.cache
def mj_model(robot: str):
  return load_model(robot).mj


@functools.cache
def _bullet_names(robot: str):
  env = load_original(robot)
  lay = layout(env)
  names, floating = lay.names, lay.floating
  env.close()
  return names, floating


def _mj_joints(mj):
  out = []
  for j in range(mj.njnt):
    out.append((mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_JOINT, j), int(mj.jnt_type[j]),
                int(mj.jnt_qposadr[j]), int(mj.jnt_dofadr[j]), int(mj.jnt_bodyid[j])))
  return out


def _axis_norm(robot: str):
  """Per-dof |MJCF axis| the port applies (1 except the Ant's ankles and Humanoid's arms)."""
  return load_model(robot).dof_axis_norm


def _free_joint(mj):
  for _, typ, qa, da, b in _mj_joints(mj):
    if typ == FREE:
      return qa, da, b
  return None


def to_mujoco(robot: str, state: BulletState, names=None):
  """(qpos, qvel) of the MuJoCo model of ``robot`` for a Bullet state (float64 numpy)."""
  mj = mj_model(robot)
  if names is None:
    names, _ = _bullet_names(robot)
  qpos = np.array(mj.qpos0, np.float64)
  qvel = np.zeros(mj.nv)
  by_name = dict(zip(names, range(len(names))))
  seen = set()
  for name, typ, qa, da, b in _mj_joints(mj):
    if typ in (HINGE, SLIDE):
      if name not in by_name:
        raise KeyError(f"{robot}: MuJoCo joint {name!r} has no PyBullet joint of that name")
      i = by_name[name]
      # the port's joint velocity is |axis| * Bullet's joint speed (env/physics.py, axis norm)
      qpos[qa], qvel[da] = state.q[i], state.qd[i] * _axis_norm(robot)[da]
      seen.add(name)
    elif typ == FREE:
      rc = quat_xyzw_to_mat(state.base_orn)            # COM frame in world
      ri = quat_wxyz_to_mat(mj.body_iquat[b])          # COM frame in body frame
      rb = rc @ ri.T
      pb = state.base_pos - rb @ mj.body_ipos[b]
      qpos[qa:qa + 3] = pb
      qpos[qa + 3:qa + 7] = mat_to_quat_wxyz(rb)
      w = np.asarray(state.base_ang)
      qvel[da:da + 3] = state.base_lin + np.cross(w, pb - state.base_pos)
      qvel[da + 3:da + 6] = rb.T @ w
    else:
      raise NotImplementedError(f"{robot}: joint {name!r} of type {typ}")
  missing = set(names) - seen
  if missing:
    raise KeyError(f"{robot}: PyBullet joints {sorted(missing)} have no MuJoCo joint")
  return qpos, qvel


def from_mujoco(robot: str, qpos, qvel, like: BulletState | None = None, names=None):
  """The Bullet state of (qpos, qvel); bookkeeping fields are taken from ``like`` if given."""
  mj = mj_model(robot)
  if names is None:
    names, _ = _bullet_names(robot)
  qpos, qvel = np.asarray(qpos, np.float64), np.asarray(qvel, np.float64)
  q, qd = np.zeros(len(names)), np.zeros(len(names))
  by_name = dict(zip(names, range(len(names))))
  base_pos, base_orn = np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0])
  base_lin, base_ang = np.zeros(3), np.zeros(3)
  for name, typ, qa, da, b in _mj_joints(mj):
    if typ in (HINGE, SLIDE):
      i = by_name[name]
      q[i], qd[i] = qpos[qa], qvel[da] / _axis_norm(robot)[da]
    elif typ == FREE:
      pb = qpos[qa:qa + 3]
      quat = qpos[qa + 3:qa + 7] / np.linalg.norm(qpos[qa + 3:qa + 7])
      rb = quat_wxyz_to_mat(quat)
      ri = quat_wxyz_to_mat(mj.body_iquat[b])
      rc = rb @ ri
      base_pos = pb + rb @ mj.body_ipos[b]
      qw = mat_to_quat_wxyz(rc)
      base_orn = np.array([qw[1], qw[2], qw[3], qw[0]])
      w = rb @ qvel[da + 3:da + 6]
      base_ang = w
      base_lin = qvel[da:da + 3] + np.cross(w, base_pos - pb)
  if like is not None:
    if like.base_orn is not None and _free_joint(mj) is None:
      base_pos, base_orn = like.base_pos.copy(), like.base_orn.copy()
      base_lin, base_ang = like.base_lin.copy(), like.base_ang.copy()
    return BulletState(base_pos, base_orn, base_lin, base_ang, q, qd, like.initial_z,
                       like.feet_contact.copy(), like.potential, like.body_xyz.copy())
  return BulletState(base_pos, base_orn, base_lin, base_ang, q, qd, None,
                     np.zeros(0), 0.0, np.zeros(3))
