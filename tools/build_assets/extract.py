"""The PyBullet multibody exactly as the original env built it, read at the zero configuration
(getJointInfo / getDynamicsInfo / getLinkState)."""
from __future__ import annotations

import numpy as np

from envdesign_jax.parity.bridge import bullet_torque_limits
from envdesign_jax.parity.convert import quat_xyzw_to_mat, xyzw_to_wxyz
from tools.build_assets.options import check


def zero_configuration(env):
  """Put every non-fixed joint at 0 with zero velocity (base left at its loaded pose)."""
  p, b = env._p, env.robot.objects[0]
  for j in range(p.getNumJoints(b)):
    if p.getJointInfo(b, j)[2] != 4:  # not JOINT_FIXED
      p.resetJointState(b, j, 0.0, 0.0)


def link_pose(p, b, l):
  """(com_pos, com_R, frame_pos, frame_R) in world for link l (-1 = base)."""
  if l == -1:
    pos, orn = p.getBasePositionAndOrientation(b)
    dyn = p.getDynamicsInfo(b, -1)
    cpos, cR = np.array(pos), quat_xyzw_to_mat(orn, normalize=True)
    ipos, iR = np.array(dyn[3]), quat_xyzw_to_mat(dyn[4], normalize=True)
    fR = cR @ iR.T
    fpos = cpos - fR @ ipos
    return cpos, cR, fpos, fR
  ls = p.getLinkState(b, l, computeForwardKinematics=1)
  return (np.array(ls[0]), quat_xyzw_to_mat(ls[1], normalize=True),
          np.array(ls[4]), quat_xyzw_to_mat(ls[5], normalize=True))


def extract(env, robot_key):
  p, r = env._p, env.robot
  check(len(r.objects) == 1, "expected one multibody")
  b = r.objects[0]
  zero_configuration(env)
  nj = p.getNumJoints(b)
  links = {}
  for l in [-1] + list(range(nj)):
    dyn = p.getDynamicsInfo(b, l)
    cpos, cR, fpos, fR = link_pose(p, b, l)
    if l == -1:
      name = p.getBodyInfo(b)[0].decode()
      info = None
      parent = None
    else:
      info = p.getJointInfo(b, l)
      name = info[12].decode()
      parent = info[16]
    links[l] = {"index": l, "name": name, "parent": parent, "mass": dyn[0],
                "inertia": np.array(dyn[2]), "ipos": np.array(dyn[3]),
                "iorn": xyzw_to_wxyz(dyn[4]), "friction": dyn[1],
                "com_pos": cpos, "com_R": cR, "frame_pos": fpos, "frame_R": fR}
    if info is not None:
      jtype = info[2]
      links[l].update({
          "joint_name": info[1].decode(), "joint_type": jtype,
          "lower": info[8], "upper": info[9],
          # the joint axis is given in the child link frame: rotate it to world
          "axis_world": (fR @ np.array(info[13])) if jtype != 4 else None,
      })
  parts = []
  for pname, part in r.parts.items():
    body_id = part.bodies[part.bodyIndex]
    if body_id != b:
      parts.append({"name": pname, "floor": True,
                    "pos": np.array(p.getBasePositionAndOrientation(body_id)[0])})
    else:
      parts.append({"name": pname, "floor": False, "link": part.bodyPartIndex})
  ordered = [j.joint_name for j in r.ordered_joints]
  gears = dict(zip(ordered, bullet_torque_limits(env)))
  return {"body": b, "links": links, "parts": parts, "ordered": ordered, "gears": gears,
          "feet": list(r.foot_list), "power": r.power, "initial_z": float(r.initial_z),
          "robot_name": r.robot_name,
          "floor_ids": list(env.stadium_scene.ground_plane_mjcf)}
