"""TD3Config: errors name the bad value; static/traced tags give STATIC_FIELDS, TRACED_FIELDS and
AgentParams; the presets."""
from __future__ import annotations

import dataclasses

import pytest

from envdesign_jax import td3
from envdesign_jax.td3 import TD3Config


@pytest.mark.parametrize("kwargs, match", [
    (dict(total_steps=1000, start_steps=0, eval_every=300), "multiple of eval_every"),
    (dict(total_steps=1000, start_steps=2000, eval_every=500), "start_steps"),
    (dict(discount=1.5), "discount"),
    (dict(batch_size=0), "batch_size"),
    (dict(hidden_sizes=()), "hidden_sizes"),
])
def test_config_errors_name_the_bad_value(kwargs, match):
  with pytest.raises(ValueError, match=match):
    TD3Config(**kwargs)


def test_each_field_is_static_or_traced_and_traced_ones_are_agent_params():
  names = [f.name for f in dataclasses.fields(TD3Config)]
  assert sorted(td3.STATIC_FIELDS + td3.TRACED_FIELDS) == sorted(names)
  assert not set(td3.STATIC_FIELDS) & set(td3.TRACED_FIELDS)
  assert [f.name for f in dataclasses.fields(td3.AgentParams)] == list(td3.TRACED_FIELDS)
  assert "hidden_sizes" in td3.STATIC_FIELDS and "infinite_bootstrap" in td3.TRACED_FIELDS
  ap = td3.agent_params(TD3Config(), discount=[0.9, 0.99])
  assert ap.tau.shape == (2,) and float(ap.discount[0]) == pytest.approx(0.9)
  with pytest.raises(ValueError, match="unknown agent parameter"):
    td3.agent_params(TD3Config(), batch_size=3)


def test_presets():
  assert td3.PRESETS["full"].config == TD3Config()
  small = td3.PRESETS["small"]
  assert (small.seeds, small.config.total_steps, small.config.hidden_sizes) == (2, 20_000,
                                                                                (64, 64))
  assert TD3Config.from_dict(small.config.to_dict()) == small.config
