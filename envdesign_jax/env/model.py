"""One robot's MJCF loaded into MuJoCo and MJX once per process, with its index arrays."""
from __future__ import annotations

import dataclasses
import functools
from typing import Any

import mujoco
import numpy as np
from mujoco import mjx

from envdesign_jax.robots import get_robot


@dataclasses.dataclass(frozen=True)
class Model:
  """The compiled MuJoCo/MJX model of one robot and the index arrays read off it (built once)."""

  mj: Any                       # mujoco.MjModel
  mx: Any                       # mjx.Model
  torso: int                    # body id of the torso
  torso_root: int               # body id of the torso's kinematic root
  part_sites: np.ndarray        # site ids of part:* (the originals' robot.parts)
  act_jnt: np.ndarray           # [nu] joint id of each actuator
  act_qpos: np.ndarray          # [nu] qpos address of each actuated joint
  act_dof: np.ndarray           # [nu] dof address of each actuated joint
  act_lo: np.ndarray            # [nu] joint range, float32
  act_hi: np.ndarray
  gear: np.ndarray              # [nu] motor gear = the torque limit (N m)
  floor_geom: int
  foot_of_geom: np.ndarray      # [ngeom, n_feet] bool
  body_mass: np.ndarray
  body_inertia: np.ndarray
  body_root: np.ndarray
  dt: float                     # physics timestep (s)
  floating: bool                # torso on a free joint (Ant, Humanoid): its pose is read current
  torso_part: int               # index of part:torso among part_sites (-1 if none)
  act_axis_norm: np.ndarray     # [nu] |MJCF axis| of each actuated joint (Bullet's dynamics)
  dof_axis_norm: np.ndarray     # [nv] the same per dof (1 for free/slide and unit axes)


@functools.cache
def load_model(robot: str) -> Model:
  """Loads ``assets/<robot>.xml`` into MuJoCo and MJX once per process."""
  spec = get_robot(robot)
  mj = mujoco.MjModel.from_xml_path(spec.asset_path)

  def name(t, i):
    return mujoco.mj_id2name(mj, t, i)

  torso = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, spec.torso)
  sites = [i for i in range(mj.nsite)
           if (name(mujoco.mjtObj.mjOBJ_SITE, i) or "").startswith("part:")]
  if mj.nu != spec.action_size:
    raise RuntimeError(f"{spec.asset}: {mj.nu} actuators, expected {spec.action_size}")
  jnt = mj.actuator_trnid[:, 0]
  feet = [mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, f) for f in spec.feet]
  if min(feet) < 0 or torso < 0 or not sites:
    raise RuntimeError(f"{spec.asset}: missing torso, feet {spec.feet} or part:* sites")
  foot_of_geom = np.stack([mj.geom_bodyid == b for b in feet], axis=-1)
  dof_axis_norm = np.ones(mj.nv, np.float32)
  for j in range(mj.njnt):
    k = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_NUMERIC,
                          "axis_norm:" + name(mujoco.mjtObj.mjOBJ_JOINT, j))
    if k >= 0:
      dof_axis_norm[mj.jnt_dofadr[j]] = mj.numeric_data[mj.numeric_adr[k]]
  site_names = [name(mujoco.mjtObj.mjOBJ_SITE, i) for i in sites]
  torso_joints = mj.jnt_type[mj.body_jntadr[torso]:mj.body_jntadr[torso] + mj.body_jntnum[torso]]
  floating = (bool(np.any(torso_joints == mujoco.mjtJoint.mjJNT_FREE))
              if mj.body_jntnum[torso] else False)
  return Model(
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
