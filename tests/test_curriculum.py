"""Curricula: scheduled values at given env steps, and a schedule acting inside a TD3 run
(the command line's --curriculum: tests/cli/test_train.py)."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envdesign_jax as E
from envdesign_jax import curriculum as C
from envdesign_jax import td3 as td3_lib
from tests.helpers import toy_envs


def test_step_and_linear_schedules_give_the_scheduled_values():
  s = C.step_schedule(0.3, 0.0, at=180_000)
  np.testing.assert_allclose([float(s(t)) for t in (0, 179_999, 180_000, 10**6)], [0.3, 0.3, 0, 0])
  lin = C.linear_schedule(1.6, 1.0, 100, 300)
  np.testing.assert_allclose([float(lin(t)) for t in (0, 100, 200, 300, 400)],
                             [1.6, 1.6, 1.3, 1.0, 1.0], atol=1e-6)
  # jittable and vmappable over traced schedule values (several curricula in one program)
  batch = jax.vmap(lambda a: C.linear_schedule(a, 0.0, 0, 10)(5))(jnp.array([1.0, 2.0]))
  np.testing.assert_allclose(np.asarray(batch), [0.5, 1.0])


def test_apply_sets_factors_and_rejects_unknown_ones():
  p = E.make_params(kappa=0.0)
  q = jax.jit(lambda t: C.apply(p, {"kappa": C.step_schedule(0.3, 0.0, at=50)}, t))
  assert float(q(10).kappa) == pytest.approx(0.3) and float(q(60).kappa) == 0.0
  with pytest.raises(ValueError, match="unknown factor"):
    C.apply(p, {"kapa": C.step_schedule(1, 0, at=1)}, 0)
  with pytest.raises(ValueError, match="t0 <= t1"):
    C.linear_schedule(1, 0, 10, 5)


def test_schedule_acts_inside_the_training_program():
  """One-step episodes paying params.reward: with reward scheduled 1 -> 3 at env step 400, the
  training episodes' mean return is 1 in the first 400 steps and 3 after."""
  env = toy_envs.ConstantReward()
  cfg = td3_lib.TD3Config(total_steps=800, start_steps=200, eval_every=400, eval_episodes=1,
                          hidden_sizes=(8,), batch_size=8)
  train = td3_lib.make_train(cfg, env, curriculum={"reward": C.step_schedule(1.0, 3.0, at=400)})
  out = jax.jit(train)(jax.random.PRNGKey(0))
  np.testing.assert_allclose(np.asarray(out.metrics["train_return"])[-2:], [1.0, 3.0], atol=1e-6)


def test_schedule_text_round_trip_and_errors():
  s = C.parse("step:0.3:0:180000")
  assert s.kind == "step" and float(s(179_999)) == pytest.approx(0.3) and float(s(180_000)) == 0
  lin = C.parse("linear:1.6:1:0:500000")
  assert float(lin(250_000)) == pytest.approx(1.3)
  for sch in (s, lin):
    back = C.parse(C.spec(sch))
    assert back.kind == sch.kind
    for f in ("start", "end", "t0", "t1"):
      assert float(getattr(back, f)) == float(getattr(sch, f))
  with pytest.raises(ValueError, match="kind must be one of"):
    C.parse("cosine:1:0:5")
  with pytest.raises(ValueError, match="takes 3 numbers"):
    C.parse("step:1:0")
  with pytest.raises(ValueError, match="must be a number"):
    C.parse("step:1:zero:5")
