"""Compatibility only, to be removed: the agent moved to envdesign_jax.td3 (and the host runner
to envdesign_jax.run). ``from envdesign_jax.agents import td3`` keeps working meanwhile."""
from envdesign_jax import td3

__all__ = ["td3"]
