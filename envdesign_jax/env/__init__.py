"""The MJX locomotion env: ``model`` (the MJCF loaded once), ``readings`` (what the originals read
off Bullet), ``physics`` (torque/PD control, Bullet's damping, the substep loop), ``locomotion``
(the pure env and ``make``), ``brax`` (brax's Env face, mixed in, and the jax shim brax's
trainers need), ``brax_registry`` (the five robots in brax's env registry)."""
from envdesign_jax.env.brax_registry import BRAX_NAMES
from envdesign_jax.env.locomotion import EnvState, LocomotionEnv, Transition, make
from envdesign_jax.env.model import Model, load_model
from envdesign_jax.env.readings import CONTACT_DIST, Readings

__all__ = ["BRAX_NAMES", "CONTACT_DIST", "EnvState", "LocomotionEnv", "Model", "Readings",
           "Transition", "load_model", "make"]
