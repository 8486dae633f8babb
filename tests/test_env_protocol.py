"""The locomotion env and the toy envs meet the Env protocol the agent relies on."""
from __future__ import annotations

import pytest

import envdesign_jax as E
from envdesign_jax.env_protocol import Env
from tests.helpers import toy_envs


@pytest.mark.parametrize("name", sorted(toy_envs.TOY_ENVS))
def test_toy_envs_meet_the_protocol(name):
  env = toy_envs.make_toy(name)
  assert isinstance(env, Env)
  assert env.action_repeat == 1 and env.episode_length >= 1


def test_locomotion_env_meets_the_protocol():
  env = E.make("hopper", action_repeat=2, episode_length=500)
  assert isinstance(env, Env)
  assert (env.action_repeat, env.episode_length) == (2, 500)
