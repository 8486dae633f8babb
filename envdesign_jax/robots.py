"""One spec per robot: which asset, which feet, how it stays alive, how it is scored.

Every fact here is read off the PyBullet originals (``pybullet_envs/robot_locomotors.py`` and
``gym_locomotion_envs.py``). Torque limits are NOT repeated here: they live once, as the motor
``gear`` of each actuator in ``assets/<robot>.xml`` (power x power_coef of the original).
"""
from __future__ import annotations

import dataclasses
import os

ASSETS_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "assets")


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

  @property
  def asset_path(self) -> str:
    return os.path.join(ASSETS_DIR, self.asset)


ROBOTS: dict[str, RobotSpec] = {
    "hopper": RobotSpec(
        name="hopper", asset="hopper.xml", obs_size=15, action_size=3, feet=("foot",),
        alive_z_min=0.8, alive_pitch_max=1.0, bullet_class="HopperBulletEnv"),
    "walker2d": RobotSpec(
        name="walker2d", asset="walker2d.xml", obs_size=22, action_size=6,
        feet=("foot", "foot_left"), alive_z_min=0.8, alive_pitch_max=1.0,
        bullet_class="Walker2DBulletEnv"),
    "halfcheetah": RobotSpec(
        name="halfcheetah", asset="halfcheetah.xml", obs_size=26, action_size=6,
        feet=("ffoot", "fshin", "fthigh", "bfoot", "bshin", "bthigh"),
        alive_pitch_max=1.0, alive_forbidden_feet=(1, 2, 4, 5), terminates=False,
        bullet_class="HalfCheetahBulletEnv"),
    "ant": RobotSpec(
        name="ant", asset="ant.xml", obs_size=28, action_size=8,
        feet=("front_left_foot", "front_right_foot", "left_back_foot", "right_back_foot"),
        alive_z_min=0.26, bullet_class="AntBulletEnv"),
    "humanoid": RobotSpec(
        name="humanoid", asset="humanoid.xml", obs_size=44, action_size=17,
        feet=("right_foot", "left_foot"), alive_value=2.0, alive_z_min=0.78,
        initial_z=0.8, cost_scale=4.25, bullet_class="HumanoidBulletEnv"),
}


def get_robot(name: str) -> RobotSpec:
  """Returns the spec of ``name``; an unknown name raises a ValueError listing the known ones."""
  if not isinstance(name, str) or name.lower() not in ROBOTS:
    raise ValueError(f"unknown robot {name!r}; known robots: {', '.join(sorted(ROBOTS))}")
  return ROBOTS[name.lower()]
