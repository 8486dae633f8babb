"""The five robots in brax's env registry, registered on import of ``envdesign_jax``::

    from brax import envs
    env = envs.get_environment("envdesign_hopper", kappa=0.5, torque_scale=1.2)

``get_environment(BRAX_NAMES[robot], **factors)`` is ``make(robot, **factors)``: the same env,
the same factor names and the same range-check errors. ``brax.envs.create`` works too, but wraps
the env in brax's own EpisodeWrapper: the env already ends episodes at its ``episode_length``
(1000 env steps), so pass ``episode_length=None`` there (or the same limit) to count it once.
"""
from __future__ import annotations

import functools

from brax import envs as brax_envs

from envdesign_jax.env.locomotion import make
from envdesign_jax.robots import ROBOTS

BRAX_NAMES: dict[str, str] = {robot: f"envdesign_{robot}" for robot in ROBOTS}


def register_brax_envs() -> None:
  """Registers every robot's ``make`` under its ``BRAX_NAMES`` name (idempotent)."""
  for robot, name in BRAX_NAMES.items():
    brax_envs.register_environment(name, functools.partial(make, robot))


register_brax_envs()
