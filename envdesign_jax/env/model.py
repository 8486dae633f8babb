"""One robot's MJCF loaded into MuJoCo and MJX once per process, with its index arrays."""
from __future__ import annotations

import copy
import dataclasses
import functools
from typing import Any

import mujoco
import numpy as np
from mujoco import mjx

from envdesign_jax.robots import get_robot

# A floor contact of a geom without a flag distance (margin = gap) touches below this (m).
CONTACT_DIST = 0.0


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
  geom_flag_dist: np.ndarray    # [ngeom] float32: a floor contact closer than this flags the foot
  body_mass: np.ndarray
  body_inertia: np.ndarray
  body_root: np.ndarray
  dt: float                     # physics timestep (s)
  floating: bool                # torso on a free joint (Ant, Humanoid): its pose is read current
  torso_part: int               # index of part:torso among part_sites (-1 if none)
  act_axis_norm: np.ndarray     # [nu] |MJCF axis| of each actuated joint (Bullet's dynamics)
  dof_axis_norm: np.ndarray     # [nv] the same per dof (1 for free/slide and unit axes)


def flag_distances(mj) -> np.ndarray:
  """[ngeom] each geom's foot-flag distance (m): its margin where margin = gap > 0 (the foot geoms,
  Bullet's contact breaking threshold of the link, tools/build_assets/options.py), else
  CONTACT_DIST (0: touching only when penetrating)."""
  flagged = (mj.geom_margin > 0) & (np.abs(mj.geom_margin - mj.geom_gap) < 1e-12)
  return np.where(flagged, mj.geom_margin, CONTACT_DIST).astype(np.float32)


def mjx_model(mj):
  """The model handed to MJX: margin - gap as the margin, gap 0. MuJoCo's own (C) pipeline applies
  contact force from distance margin - gap on and reports the contact from margin on; MJX's JAX
  collision driver ignores gap (its includemargin is the margin), so a foot with margin = gap = d
  would be pushed from d above the floor. With margin - gap (= 0) MJX's physics is the asset's
  MuJoCo meaning (and bit-identical to the assets before the flag distances); MJX still reports
  the signed distance of every candidate pair, which ``readings.feet_contact`` compares with d."""
  mj_x = copy.deepcopy(mj)
  mj_x.geom_margin[:] = mj.geom_margin - mj.geom_gap
  mj_x.geom_gap[:] = 0.0
  return mjx.put_model(mj_x)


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
      mj=mj, mx=mjx_model(mj), torso=torso, torso_root=int(mj.body_rootid[torso]),
      part_sites=np.asarray(sites), act_jnt=jnt.copy(), act_qpos=mj.jnt_qposadr[jnt].copy(),
      act_dof=mj.jnt_dofadr[jnt].copy(), act_lo=mj.jnt_range[jnt, 0].astype(np.float32),
      act_hi=mj.jnt_range[jnt, 1].astype(np.float32), gear=mj.actuator_gear[:, 0].copy(),
      floor_geom=mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_GEOM, "floor"),
      foot_of_geom=foot_of_geom, geom_flag_dist=flag_distances(mj),
      body_mass=mj.body_mass.astype(np.float32),
      body_inertia=mj.body_inertia.astype(np.float32), body_root=mj.body_rootid.copy(),
      dt=float(mj.opt.timestep), floating=floating,
      torso_part=site_names.index("part:torso") if "part:torso" in site_names else -1,
      act_axis_norm=dof_axis_norm[mj.jnt_dofadr[jnt]].copy(), dof_axis_norm=dof_axis_norm)
