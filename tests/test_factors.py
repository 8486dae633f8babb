"""Traced env factors are range-checked wherever they enter: make_params, the checked
``replace`` / ``with_values`` and ``batch_params`` (the README's way to batch conditions),
conditions and curricula (issue 12)."""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from envdesign_jax import curriculum as C
from envdesign_jax import factors as F
from envdesign_jax import run
from envdesign_jax.env import make
from envdesign_jax.td3 import TD3Config, agent_params
from tests.helpers.toy_envs import make_toy

BAD_ENV = [(dict(kappa=5.0), "kappa must be a number in"),
           (dict(kappa=[0.0, 1.5]), "kappa"),
           (dict(torque_scale=float("nan")), "torque_scale must be a finite number > 0"),
           (dict(torque_scale=0.0), "torque_scale"),
           (dict(init_noise=-0.1), "init_noise"),
           (dict(survival_bonus=float("inf")), "survival_bonus"),
           (dict(kappa="abc"), "kappa must be a number in .* got 'abc'"),
           (dict(kapa=0.1), "unknown env factor")]


@pytest.mark.parametrize("values, match", BAD_ENV)
def test_every_way_of_setting_env_factors_checks_the_range(values, match):
  p = F.make_params()
  with pytest.raises(ValueError, match=match):
    F.make_params(**values)
  with pytest.raises(ValueError, match=match):
    p.with_values(**values)
  with pytest.raises(ValueError, match=match):
    F.batch_params(p, 2, **values)
  if "kapa" not in values:      # dataclasses.replace names an unknown field with a TypeError
    with pytest.raises(ValueError, match=match):
      F.batch_params(p, 2).replace(**values)


def test_batch_params_broadcasts_and_sets_values():
  p = F.make_params(survival_bonus=2.0)
  b = F.batch_params(p, kappa=[0.0, 0.5, 1.0])
  np.testing.assert_allclose(b.kappa, [0, 0.5, 1])
  np.testing.assert_allclose(b.survival_bonus, [2, 2, 2])
  b = F.batch_params(p, 4, torque_scale=jnp.linspace(0.6, 1.6, 4))
  assert b.kappa.shape == (4,) and b.torque_scale.shape == (4,)
  with pytest.raises(ValueError, match="batch size"):
    F.batch_params(p, kappa=[0.0, 0.5], torque_scale=[1.0, 1.0, 1.0])
  with pytest.raises(ValueError, match="batch size"):
    F.batch_params(p)


@pytest.mark.parametrize("values, match", [
    (dict(discount=5.0), "discount must be a number in \\[0, 1\\]"),
    (dict(actor_lr=float("nan")), "actor_lr must be a finite number >= 0"),
    (dict(expl_noise=-1.0), "expl_noise must be a finite number >= 0"),
    (dict(tau=[0.1, 2.0]), "tau"),
    (dict(infinite_bootstrap=0.5), "infinite_bootstrap"),
])
def test_agent_values_are_checked_in_agent_params_and_conditions(values, match):
  config = TD3Config(total_steps=200, start_steps=100, eval_every=100)
  with pytest.raises(ValueError, match=match):
    agent_params(config, **values)
  if not isinstance(next(iter(values.values())), list):
    with pytest.raises(ValueError, match=match):
      run.condition_params(make_toy("point_mass"), config, None, [{}, values])


def test_condition_env_factors_are_checked():
  env = make("hopper")
  config = TD3Config(total_steps=200, start_steps=100, eval_every=100)
  with pytest.raises(ValueError, match="kappa must be a number in"):
    run.condition_params(env, config, None, [{"kappa": 0.5}, {"kappa": 2.0}])
  with pytest.raises(ValueError, match="torque_scale"):
    run.condition_params(env, config, {"torque_scale": float("nan")}, None)


@pytest.mark.parametrize("spec, match", [
    ({"torque_scale": "step:nan:1:100"}, "curriculum torque_scale: start value: torque_scale"),
    ({"kappa": "step:5:0:100"}, "curriculum kappa: start value: kappa must be"),
    ({"kappa": "linear:0:1.5:0:100"}, "curriculum kappa: end value"),
    ({"kappa": "step:0.3:0:nan"}, "at must be"),
    ({"kappa": "linear:0.3:0:0:inf"}, "t0 <= t1"),
])
def test_curriculum_values_are_checked(spec, match):
  with pytest.raises(ValueError, match=match):
    run.curriculum_specs(spec)
  if "nan" not in str(spec) and "inf" not in str(spec):
    (k, v), = spec.items()
    with pytest.raises(ValueError, match=match):
      C.apply(F.make_params(), {k: C.parse(v)}, 0)
