"""The MJX locomotion env: ``model`` (the MJCF loaded once), ``readings`` (what the originals read
off Bullet), ``physics`` (torque/PD control, Bullet's damping, the substep loop), ``locomotion``
(the pure env and ``make``), ``brax`` (brax's Env face, mixed in)."""
from envdesign_jax.env.locomotion import EnvState, LocomotionEnv, Transition, make
from envdesign_jax.env.model import Model, load_model
from envdesign_jax.env.readings import CONTACT_DIST, Readings

__all__ = ["CONTACT_DIST", "EnvState", "LocomotionEnv", "Model", "Readings", "Transition",
           "load_model", "make"]
