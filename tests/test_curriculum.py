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


# -- per-condition curricula (curriculum_<factor>): schedules as data, in one program --

_CFG = td3_lib.TD3Config(total_steps=800, start_steps=200, eval_every=400, eval_episodes=1,
                         hidden_sizes=(8,), batch_size=8)


def _periods(conditions, seeds=(0, 1)):
  """train_return [period, condition, seed] of a one-program run of ``conditions`` on
  ConstantReward (one-step episodes paying params.reward: the mean reward of each period)."""
  from envdesign_jax.run.conditions import condition_params
  from envdesign_jax.run.sharding import BatchedProgram
  env = toy_envs.ConstantReward()
  tp, ep, ap = condition_params(env, _CFG, None, conditions)
  prog = BatchedProgram(td3_lib.TD3(_CFG, env))
  state = prog.init(jnp.stack([jax.random.PRNGKey(s) for s in seeds]), tp)
  state, _ = prog.period(state, -1, tp, ep, ap)
  out = []
  for p in range(_CFG.total_steps // _CFG.eval_every):
    state, m = prog.period(state, p, tp, ep, ap)
    out.append(np.asarray(m["train_return"]))
  return np.stack(out), tp


def test_conditions_with_and_without_schedules_train_in_one_program():
  """Hand values: a fixed reward 2; a step 1 -> 3 at env step 400; a linear 1 -> 3 over env
  steps 0..800, whose reward at step t is 1 + t / 400: period means 1 + 199.5 / 400 and
  1 + 599.5 / 400."""
  ret, tp = _periods([{"reward": 2.0}, {"curriculum_reward": "step:1:3:400"},
                      {"curriculum_reward": "linear:1:3:0:800"}])
  assert isinstance(tp, C.Scheduled)
  want = np.array([[2.0, 1.0, 1.0 + 199.5 / 400], [2.0, 3.0, 1.0 + 599.5 / 400]])
  np.testing.assert_allclose(ret, np.repeat(want[:, :, None], 2, axis=2), rtol=1e-5)


def test_a_fixed_condition_is_the_same_beside_a_schedule():
  """The constant schedule a fixed condition gets beside a curriculum changes none of its
  numbers: condition 0's training matches the run without any schedule, bit for bit."""
  plain, tp = _periods([{"reward": 2.0}, {"reward": 1.0}])
  mixed, _ = _periods([{"reward": 2.0}, {"curriculum_reward": "step:1:3:400"}])
  assert not isinstance(tp, C.Scheduled)
  np.testing.assert_array_equal(plain[:, 0], mixed[:, 0])


def test_schedule_keys_are_checked_in_one_line():
  from envdesign_jax.run.conditions import condition_params
  env = E.make("hopper")
  for cond, msg in [({"kappa": 0.5, "curriculum_kappa": "step:1:0:10"}, "both set and scheduled"),
                    ({"curriculum_kappa": "step:1:0"}, "curriculum_kappa: .*takes 3 numbers"),
                    ({"curriculum_kappa": "step:5:0:10"}, "curriculum_kappa: .*start value"),
                    ({"curriculum_kapa": "step:1:0:10"}, "unknown condition key.*curriculum_kapa")]:
    with pytest.raises(ValueError, match=msg):
      condition_params(env, _CFG, None, [{}, cond])


def test_the_first_reset_uses_the_schedule_at_step_0():
  """kappa scheduled 1 -> 0: the run's first episode starts from U(kappa lo, kappa hi) with
  kappa 1 (joints spread over their ranges), not from the default U(-0.1, 0.1)."""
  from envdesign_jax.run.conditions import condition_params
  env = E.make("hopper")
  tp, _, _ = condition_params(env, _CFG, None, [{}, {"curriculum_kappa": "step:1:0:400"}])
  td3 = td3_lib.TD3(_CFG, env)
  init = jax.vmap(td3.init, in_axes=(None, 0))
  state = init(jax.random.PRNGKey(3), tp)
  qpos = np.asarray(state.env_state.data.qpos)
  joints = qpos[:, -3:]                 # Hopper's thigh, leg, foot
  assert np.abs(joints[0]).max() <= 0.1 + 1e-6 and np.abs(joints[1]).max() > 0.1
