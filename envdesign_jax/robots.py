"""The one robot table: asset, feet, alive rule, scoring, Bullet class, source MJCF, torque limits.

Every fact here is read off the PyBullet originals (``pybullet_envs/robot_locomotors.py`` and
``gym_locomotion_envs.py``, ``pybullet_data/mjcf/``). The env reads each motor's torque limit from
the ``gear`` of ``assets/<robot>.xml``, which tools/build_assets builds from the originals'
power x power_coef and checks against ``torque_limits`` here (as tests/tools/test_assets.py does).
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import os
import xml.etree.ElementTree as ET

_PACKAGE_DIR = os.path.dirname(os.path.abspath(__file__))
# The source of the MJCF files: the repository's top-level assets/ (tools/build_assets writes it).
SOURCE_ASSETS_DIR = os.path.join(os.path.dirname(_PACKAGE_DIR), "assets")
# What the envs load: the copy a wheel ships as package data in envdesign_jax/assets/ (setup.py
# maps the package envdesign_jax.assets onto the top-level assets/), else, in a source checkout
# (editable install or the repository on sys.path), the source itself.
_PACKAGED_ASSETS_DIR = os.path.join(_PACKAGE_DIR, "assets")
ASSETS_DIR = _PACKAGED_ASSETS_DIR if os.path.isdir(_PACKAGED_ASSETS_DIR) else SOURCE_ASSETS_DIR


@dataclasses.dataclass(frozen=True)
class RobotSpec:
  """Static description of one robot (hashable, so it can key compiled programs)."""

  name: str
  asset: str                      # file name under assets/
  obs_size: int
  action_size: int
  feet: tuple[str, ...]           # bodies whose floor contact is reported, in foot_list order
  alive_value: float = 1.0        # the alive reward's positive value (the survival bonus)
  alive_z_min: float | None = None      # alive needs torso z > this
  alive_pitch_max: float | None = None  # alive needs |pitch| < this
  alive_forbidden_feet: tuple[int, ...] = ()  # alive needs these (lagged) contact flags off
  terminates: bool = True         # HalfCheetah never ends an episode on a fall
  initial_z: float | None = None  # Humanoid forces 0.8; others take torso z after reset
  cost_scale: float = 1.0         # Humanoid multiplies electricity and stall costs by 4.25
  torso: str = "torso"
  bullet_class: str = ""          # the original env class in pybullet_envs.gym_locomotion_envs
  source_mjcf: str = ""           # the original's file in pybullet_data/mjcf/
  bullet_mass: float = 0.0        # total mass as PyBullet reads that file (kg, getDynamicsInfo)
  # (joint, max torque power x power_coef in N m), in the original's robot.ordered_joints order
  torque_limits: tuple[tuple[str, float], ...] = ()

  @property
  def asset_path(self) -> str:
    """The MJCF file of this robot; a clear error when the install lacks it."""
    path = os.path.join(ASSETS_DIR, self.asset)
    if not os.path.isfile(path):
      raise FileNotFoundError(
          f"robot model {path} not found: the MJCF files ship in the wheel as envdesign_jax/assets "
          "or live in the repository's assets/; reinstall the package (pip install envdesign_jax) "
          "or run from a full checkout")
    return path


def _limits(*groups):
  """((names, torque), ...) -> ((name, torque), ...) in the order given."""
  return tuple((n, float(t)) for names, t in groups for n in names.split())


_ANT = " ".join(f"hip_{i} ankle_{i}" for i in range(1, 5))
_HUMANOID_LEG = (("{s}_hip_x {s}_hip_z", 41), ("{s}_hip_y", 123), ("{s}_knee", 82))


ROBOTS: dict[str, RobotSpec] = {
    "hopper": RobotSpec(
        name="hopper", asset="hopper.xml", obs_size=15, action_size=3, feet=("foot",),
        alive_z_min=0.8, alive_pitch_max=1.0, bullet_class="HopperBulletEnv",
        source_mjcf="hopper.xml", bullet_mass=15.82,
        torque_limits=_limits(("thigh_joint leg_joint foot_joint", 75))),
    "walker2d": RobotSpec(
        name="walker2d", asset="walker2d.xml", obs_size=22, action_size=6,
        feet=("foot", "foot_left"), alive_z_min=0.8, alive_pitch_max=1.0,
        bullet_class="Walker2DBulletEnv", source_mjcf="walker2d.xml", bullet_mass=23.68,
        torque_limits=_limits(("thigh_joint leg_joint", 40), ("foot_joint", 12),
                              ("thigh_left_joint leg_left_joint", 40), ("foot_left_joint", 12))),
    "halfcheetah": RobotSpec(
        name="halfcheetah", asset="halfcheetah.xml", obs_size=26, action_size=6,
        feet=("ffoot", "fshin", "fthigh", "bfoot", "bshin", "bthigh"),
        alive_pitch_max=1.0, alive_forbidden_feet=(1, 2, 4, 5), terminates=False,
        bullet_class="HalfCheetahBulletEnv", source_mjcf="half_cheetah.xml", bullet_mass=38.19,
        torque_limits=_limits(("bthigh", 108), ("bshin", 81), ("bfoot", 54), ("fthigh", 126),
                              ("fshin", 54), ("ffoot", 27))),
    "ant": RobotSpec(
        name="ant", asset="ant.xml", obs_size=28, action_size=8,
        feet=("front_left_foot", "front_right_foot", "left_back_foot", "right_back_foot"),
        alive_z_min=0.26, bullet_class="AntBulletEnv", source_mjcf="ant.xml", bullet_mass=182.2,
        torque_limits=_limits((_ANT, 250))),
    "humanoid": RobotSpec(
        name="humanoid", asset="humanoid.xml", obs_size=44, action_size=17,
        feet=("right_foot", "left_foot"), alive_value=2.0, alive_z_min=0.78,
        initial_z=0.8, cost_scale=4.25, bullet_class="HumanoidBulletEnv",
        source_mjcf="humanoid_symmetric.xml", bullet_mass=42.12,
        torque_limits=_limits(
            ("abdomen_z abdomen_y abdomen_x", 41),
            *((n.format(s="right"), t) for n, t in _HUMANOID_LEG),
            *((n.format(s="left"), t) for n, t in _HUMANOID_LEG),
            ("right_shoulder1 right_shoulder2 right_elbow", 30.75),
            ("left_shoulder1 left_shoulder2 left_elbow", 30.75))),
}


def get_robot(name: str) -> RobotSpec:
  """Returns the spec of ``name``; an unknown name raises a ValueError listing the known ones."""
  if not isinstance(name, str) or name.lower() not in ROBOTS:
    raise ValueError(f"unknown robot {name!r}; known robots: {', '.join(sorted(ROBOTS))}")
  return ROBOTS[name.lower()]


def mjcf_digest(text: str) -> str:
  """What a model file says, as 12 hex digits: the sha256 of its canonical XML (C14N 2.0:
  attributes in order, comments and the whitespace between elements dropped), so that a comment
  or a re-indent keeps the digest and any changed element or attribute value changes it."""
  try:
    canon = ET.canonicalize(text, strip_text=True)
  except ET.ParseError as e:
    raise ValueError(f"not a well-formed MJCF file ({e}); its physics digest needs the XML") \
        from None
  return hashlib.sha256(canon.encode()).hexdigest()[:12]


@functools.cache
def asset_digest(name: str) -> str | None:
  """mjcf_digest of the file ``name``'s envs load (assets/<robot>.xml): the physics a run folder
  records as "asset" (run.folder), so that runs of an asset changed since are told apart. None
  for a name not in ROBOTS (a run of an env object, labelled by its class: physics unknown)."""
  if not isinstance(name, str) or name.lower() not in ROBOTS:
    return None
  with open(get_robot(name).asset_path) as f:
    return mjcf_digest(f.read())


def env_asset(env) -> str | None:
  """asset_digest of a run's env: a robot name's, or an envdesign_jax env object's by its
  RobotSpec (a wrapper that passes attributes through, as brax's do, included); None for another
  env object (a toy, or one of the user's: its physics not known here)."""
  if isinstance(env, str):
    return asset_digest(env)
  spec = getattr(env, "spec", None)
  return asset_digest(spec.name) if isinstance(spec, RobotSpec) else None


def run_robot(label: str, record: dict | None) -> str:
  """The robot of a run labelled ``label`` (its config.json's "robot"): the label when it is one
  of ROBOTS, else, for a run of an env object (labelled by its class), the robot its record's
  "env" names (run.programs.env_identity), else the label."""
  env = (record or {}).get("env")
  if label in ROBOTS or not isinstance(env, dict):
    return label
  return env.get("config", {}).get("robot", label)


def other_asset(robot: str, record: dict | None) -> str | None:
  """Why the run of ``record`` (its config.json) is of another model file than the one
  ``robot``'s envs load now, as "another assets/<robot>.xml (asset A; today's B)"; None when it
  is today's or not known (a record from before "asset", or a robot not in ROBOTS). ``robot``
  is read through run_robot: an env object's run is of the robot its "env" names."""
  robot = run_robot(robot, record)
  recorded, now = (record or {}).get("asset"), asset_digest(robot)
  if recorded is None or now is None or recorded == now:
    return None
  return f"another assets/{robot}.xml (asset {recorded}; today's {now})"
