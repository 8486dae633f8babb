"""One original env and 200 recorded random-action transitions per robot, shared by the parity
tests (built once per session, on first use)."""
import functools

import pytest

from envdesign_jax.parity import bridge


@functools.cache
def _recorded(robot):
  env = bridge.load_original(robot, seed=0)
  return env, bridge.record(robot, 200, seed=1, env=env)


@pytest.fixture(scope="session")
def recorded():
  """``recorded(robot) -> (original env, transitions)``."""
  return _recorded
