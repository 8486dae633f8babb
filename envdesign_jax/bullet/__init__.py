"""Bridge to the ORIGINAL PyBullet locomotion envs (``pybullet_envs`` in the pybullet wheel).

``original``: load the original env, read/write its full state, record random-action transitions.
``convert``: move a state between PyBullet's conventions and the MuJoCo model's qpos/qvel.
``port``: build the port's EnvState from a (converted) state and evaluate the port on it.
"""
from envdesign_jax.bullet.original import (BulletState, Transition, get_state, layout,
                                           load_original, record, set_state)

__all__ = ["BulletState", "Transition", "get_state", "layout", "load_original", "record",
           "set_state", "to_mujoco", "from_mujoco"]


def to_mujoco(robot, state):
  from envdesign_jax.bullet.convert import to_mujoco as f
  return f(robot, state)


def from_mujoco(robot, qpos, qvel, like=None):
  from envdesign_jax.bullet.convert import from_mujoco as f
  return f(robot, qpos, qvel, like)
