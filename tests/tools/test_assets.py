"""Checks of the committed MJCF assets (assets/*.xml, written by tools/build_assets/).

Fast and PyBullet-free: only mujoco and numpy. The facts they are held to are the robot table's
(envdesign_jax/robots.py), measured from PyBullet 3.2.7: total mass (getDynamicsInfo masses summed
over all links), torque limits (power x power_coef), feet, source MJCF."""
import importlib.util
import os
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from envdesign_jax.robots import ROBOTS as ROBOT_TABLE
from envdesign_jax.robots import SOURCE_ASSETS_DIR as ASSETS
from tools.build_assets.options import solver_options

ROBOTS = list(ROBOT_TABLE)


def load(name):
  return mujoco.MjModel.from_xml_path(os.path.join(ASSETS, f"{name}.xml"))


def custom_text(m, name):
  i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TEXT, name)
  assert i >= 0, f"missing custom text {name}"
  adr, size = m.text_adr[i], m.text_size[i]
  return bytes(m.text_data[adr:adr + size]).decode().rstrip("\x00").split()


@pytest.mark.parametrize("name", ROBOTS)
def test_loads_and_options(name):
  m = load(name)
  assert m.opt.timestep == pytest.approx(0.0165 / 4)
  assert np.allclose(m.opt.gravity, [0, 0, -9.8])
  assert m.opt.solver == mujoco.mjtSolver.mjSOL_NEWTON
  assert m.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL
  assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor") >= 0
  assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "torso") >= 0
  assert np.all(m.geom_condim == 3)
  # the solver the builder gives this robot (HalfCheetah's calibration, PARITY.md note G)
  iterations, solref = solver_options(name)
  assert m.opt.iterations == iterations and m.opt.ls_iterations == 4
  assert np.allclose(m.geom_solref, solref)
  d = mujoco.MjData(m)
  for _ in range(50):
    mujoco.mj_step(m, d)
  assert np.all(np.isfinite(d.qpos))


@pytest.mark.parametrize("name", ROBOTS)
def test_total_mass(name):
  m = load(name)
  assert m.body_mass.sum() == pytest.approx(ROBOT_TABLE[name].bullet_mass, rel=1e-3)
  # every body but the world carries mass (dummy links are folded into real bodies)
  assert np.all(m.body_mass[1:] > 0)


@pytest.mark.parametrize("name", ROBOTS)
def test_actuators(name):
  m = load(name)
  assert m.nu == len(ROBOT_TABLE[name].torque_limits)
  for a, (joint, torque) in enumerate(ROBOT_TABLE[name].torque_limits):
    assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) == joint
    assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, m.actuator_trnid[a, 0]) == joint
    assert m.actuator_gear[a, 0] == pytest.approx(torque)
    assert not m.actuator_ctrllimited[a]


@pytest.mark.parametrize("name", ROBOTS)
def test_root(name):
  m = load(name)
  jt = mujoco.mjtJoint
  if name in ("ant", "humanoid"):
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "root")
    assert j == 0 and m.jnt_type[0] == jt.mjJNT_FREE
  else:
    x, z, y = (("ignore1", "ignore2", "ignore3") if name == "hopper"
               else ("ignorex", "ignorez", "ignorey"))
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in (x, z, y)]
    assert ids == [0, 1, 2]
    assert [m.jnt_type[i] for i in ids] == [jt.mjJNT_SLIDE, jt.mjJNT_SLIDE, jt.mjJNT_HINGE]
    assert not any(m.jnt_limited[i] for i in ids)
    assert np.allclose(m.qpos0[:3], 0)


@pytest.mark.parametrize("name", ROBOTS)
def test_custom_texts_and_sites(name):
  m = load(name)
  parts = custom_text(m, "parts")
  assert parts[-1] == "floor" and "torso" in parts
  for p in parts:
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "part:" + p) >= 0, p
  feet = custom_text(m, "feet")
  assert feet == list(ROBOT_TABLE[name].feet)
  for f in feet:
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f) >= 0


def _source_ranges(path):
  root = ET.parse(path).getroot()
  comp = root.find("compiler")
  scale = np.pi / 180 if comp.get("angle", "degree") == "degree" else 1.0
  dflt = root.find("default")
  dj = dflt.find("joint").attrib if dflt is not None and dflt.find("joint") is not None else {}
  out = {}
  for j in root.find("worldbody").iter("joint"):
    a = dict(dj)
    a.update(j.attrib)
    if a.get("limited", "false") == "true" and "range" in a:
      out[a["name"]] = np.array([float(v) for v in a["range"].split()]) * scale
    else:
      out[a["name"]] = None
  return out


@pytest.mark.parametrize("name", ROBOTS)
def test_joint_ranges_match_source(name):
  m = load(name)
  spec = importlib.util.find_spec("pybullet_data")
  names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt)]
  if spec is None:
    # without the sources, at least all actuated joints must be limited
    for joint, _ in ROBOT_TABLE[name].torque_limits:
      assert m.jnt_limited[names.index(joint)]
    pytest.skip("pybullet_data not installed: source ranges not compared")
  src = _source_ranges(os.path.join(os.path.dirname(spec.origin), "mjcf",
                                    ROBOT_TABLE[name].source_mjcf))
  for j, n in enumerate(names):
    if n == "root":
      continue
    assert n in src, n
    if src[n] is None:
      assert not m.jnt_limited[j], n
    else:
      assert m.jnt_limited[j], n
      assert np.allclose(m.jnt_range[j], src[n], atol=1e-9), n
  assert {n for n in src} == {n for n in names if n != "root"}
