"""The toy envs meet the Env protocol the agent relies on; step_counts reads it."""
from __future__ import annotations

import pytest

from envdesign_jax.env_protocol import Env, step_counts
from tests.helpers import toy_envs


@pytest.mark.parametrize("name", sorted(toy_envs.TOY_ENVS))
def test_toy_envs_meet_the_protocol(name):
  env = toy_envs.make_toy(name)
  assert isinstance(env, Env)
  assert step_counts(env) == (1, env.episode_length)
