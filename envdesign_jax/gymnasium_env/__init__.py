"""The gymnasium face: the five ports registered under ids that mirror the PyBullet names, on
import of this module (gymnasium is the optional extra ``gym``)::

    import gymnasium
    import envdesign_jax.gymnasium_env  # registers envdesign_jax/HopperBulletEnv-v0 ...
    env = gymnasium.make("envdesign_jax/HopperBulletEnv-v0", kappa=0.5, torque_scale=1.2)
    envs = gymnasium.make_vec("envdesign_jax/HopperBulletEnv-v0", num_envs=64, kappa=0.5)

Factors are ``envdesign_jax.make``'s keyword options (static and traced alike). ``make`` gives
``single.LocomotionGymEnv`` (numpy, render_mode="rgb_array"), ``make_vec`` the jitted, vmapped
``vector.LocomotionVectorEnv`` (same-step autoreset).
"""
from __future__ import annotations

import gymnasium

from envdesign_jax.gymnasium_env.single import LocomotionGymEnv
from envdesign_jax.gymnasium_env.vector import LocomotionVectorEnv

NAMESPACE = "envdesign_jax"
# The PyBullet originals' ids (pybullet_envs) and the reward thresholds they were registered with.
BULLET_IDS = {"hopper": ("HopperBulletEnv-v0", 2500.0),
              "walker2d": ("Walker2DBulletEnv-v0", 2500.0),
              "halfcheetah": ("HalfCheetahBulletEnv-v0", 3000.0),
              "ant": ("AntBulletEnv-v0", 2500.0),
              "humanoid": ("HumanoidBulletEnv-v0", None)}
GYM_IDS: dict[str, str] = {robot: f"{NAMESPACE}/{name}" for robot, (name, _) in BULLET_IDS.items()}


def register_gymnasium_envs() -> None:
  """Registers every robot's single and vector env under ``GYM_IDS`` (again: replaced)."""
  for robot, (_, threshold) in BULLET_IDS.items():
    gid = GYM_IDS[robot]
    gymnasium.registry.pop(gid, None)   # re-import (importlib.reload) re-registers quietly
    gymnasium.register(id=gid, entry_point=LocomotionGymEnv, vector_entry_point=LocomotionVectorEnv,
                       reward_threshold=threshold, kwargs={"robot": robot})


register_gymnasium_envs()

__all__ = ["GYM_IDS", "LocomotionGymEnv", "LocomotionVectorEnv", "register_gymnasium_envs"]
