"""envdesign_jax: how RL environment design changes what an agent learns, in JAX.

MJX ports of the PyBullet locomotion envs (Hopper, Walker2D, HalfCheetah, Ant, Humanoid) with the
study's environment-design factors as jittable options, a vmapped TD3, and parity checks.
"""
import os

# MuJoCo picks its OpenGL backend when it is first imported (here, by env): without a display,
# EGL (headless) for envdesign_jax.render unless MUJOCO_GL says otherwise; simulation ignores it.
# Where no libEGL is installed (a bare GPU image), "disable": mujoco >= 4 imports its renderer
# at import time, and PyOpenGL without libEGL raises there (an AttributeError, not ImportError).
if not os.environ.get("DISPLAY"):
  import ctypes.util
  os.environ.setdefault("MUJOCO_GL", "egl" if ctypes.util.find_library("EGL") else "disable")

# then: mujoco.mjx imported without its "Failed to import warp" notices (quiet_imports.py)
from envdesign_jax import quiet_imports  # noqa: E402, F401
from envdesign_jax.env import EnvState, LocomotionEnv, Transition, load_model, make  # noqa: E402
from envdesign_jax.env_protocol import Env  # noqa: E402
from envdesign_jax.factors import EnvConfig, EnvParams, batch_params, make_params  # noqa: E402
from envdesign_jax.robots import ROBOTS, RobotSpec, get_robot  # noqa: E402

__all__ = ["ROBOTS", "Env", "EnvConfig", "EnvParams", "EnvState", "LocomotionEnv", "RobotSpec",
           "Transition", "batch_params", "get_robot", "load_model", "make", "make_params"]
