"""TD3 unit tests: targets, the replay buffer, known Q values of probe envs, seed independence
under vmap, a learning smoke test, the start phase, checkpoints and resume.

Compiled programs are shared through module-scope fixtures; networks and runs are tiny.
"""
from __future__ import annotations

import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from envdesign_jax.agents import buffer as buffer_lib
from envdesign_jax.agents import probe_envs, runner, td3 as td3_lib
from envdesign_jax.agents.td3 import TD3Config

# ----------------------------------------------------------------------------------------------
# Targets
# ----------------------------------------------------------------------------------------------


def _crafted_critic(a, b):
  """A critic MLP (hidden 2, 2) on [obs, action] with Q = a * relu(obs) + b, ignoring action."""
  z = lambda *s: jnp.zeros(s, jnp.float32)
  return {"params": {
      "Dense_0": {"kernel": z(2, 2).at[0, 0].set(1.0), "bias": z(2)},
      "Dense_1": {"kernel": z(2, 2).at[0, 0].set(1.0), "bias": z(2)},
      "Dense_2": {"kernel": z(2, 1).at[0, 0].set(a), "bias": jnp.full((1,), b, jnp.float32)},
  }}


@pytest.fixture(scope="module")
def target_setup():
  nets = td3_lib.Networks(1, 1, (2, 2))
  agent = td3_lib.init_agent(nets, jax.random.PRNGKey(0))
  # Q1 = 2 relu(s') + 1, Q2 = 3 relu(s') - 1: min is Q2 at s' = 0.5 (0.5), Q1 at s' = 3 (7).
  agent = agent.replace(critic_target={"q1": _crafted_critic(2.0, 1.0),
                                       "q2": _crafted_critic(3.0, -1.0)})
  batch = buffer_lib.Batch(
      obs=jnp.zeros((5, 1)), action=jnp.zeros((5, 1)),
      reward=jnp.array([1.0, 2.0, 3.0, 4.0, 5.0]),
      next_obs=jnp.array([[0.5], [3.0], [3.0], [0.5], [0.5]]),
      terminated=jnp.array([0.0, 0.0, 1.0, 0.0, 1.0]),
      truncated=jnp.array([0.0, 1.0, 0.0, 1.0, 1.0]))
  return nets, agent, batch


@pytest.mark.parametrize("bootstrap, expected", [
    # time limit terminal: only the row that neither fell nor hit the limit bootstraps
    (False, [1 + 0.99 * 0.5, 2.0, 3.0, 4.0, 5.0]),
    # infinite bootstrap: time-limit rows bootstrap too; falls (rows 2 and 4) never do
    (True, [1 + 0.99 * 0.5, 2 + 0.99 * 7.0, 3.0, 4 + 0.99 * 0.5, 5.0]),
])
def test_td3_target_hand_computed(target_setup, bootstrap, expected):
  nets, agent, batch = target_setup
  ap = td3_lib.agent_params(TD3Config(), infinite_bootstrap=float(bootstrap), policy_noise=0.0)
  noise = jax.random.normal(jax.random.PRNGKey(1), batch.action.shape)
  y = td3_lib.td3_target(nets, ap, agent, batch, noise)
  np.testing.assert_allclose(np.asarray(y), expected, rtol=1e-6)


def test_delayed_update_moves_actor_and_targets_only_when_asked(target_setup):
  nets, _, batch = target_setup
  agent = td3_lib.init_agent(nets, jax.random.PRNGKey(3))
  ap = td3_lib.agent_params(TD3Config())
  key = jax.random.PRNGKey(4)
  a1, _, aloss = td3_lib.update(nets, ap, agent, batch, key, update_actor=False)
  same = lambda x, y: all(np.array_equal(p, q) for p, q in zip(jax.tree.leaves(x),
                                                                 jax.tree.leaves(y)))
  assert same(a1.actor, agent.actor) and same(a1.critic_target, agent.critic_target)
  assert not same(a1.critic, agent.critic) and np.isnan(aloss)
  a2, _, _ = td3_lib.update(nets, ap, agent, batch, key, update_actor=True)
  assert not same(a2.actor, agent.actor)
  # soft update: target' = tau * critic' + (1 - tau) * target
  exp = jax.tree.map(lambda t, c: 0.005 * c + 0.995 * t, agent.critic_target, a2.critic)
  for x, y in zip(jax.tree.leaves(exp), jax.tree.leaves(a2.critic_target)):
    np.testing.assert_allclose(x, y, rtol=1e-6, atol=1e-7)


# ----------------------------------------------------------------------------------------------
# Buffer
# ----------------------------------------------------------------------------------------------


def _fill(buf, values):
  for v in values:
    buf = buffer_lib.add(buf, jnp.full((2,), v), jnp.full((1,), v), v, jnp.full((2,), v + 0.5),
                         0.0, 1.0)
  return buf


def test_buffer_wraps_around_and_overwrites_oldest():
  buf = _fill(buffer_lib.init(5, 2, 1), [float(i) for i in range(8)])
  assert int(buf.size) == 5 and int(buf.ptr) == 3
  # slots 0..2 hold the newest (5, 6, 7); 3, 4 still the older 3, 4; 0, 1, 2 are gone
  np.testing.assert_array_equal(np.asarray(buf.reward), [5.0, 6.0, 7.0, 3.0, 4.0])
  np.testing.assert_array_equal(np.asarray(buf.obs[:, 0]), [5.0, 6.0, 7.0, 3.0, 4.0])
  np.testing.assert_array_equal(np.asarray(buf.next_obs[:, 1]), [5.5, 6.5, 7.5, 3.5, 4.5])
  assert np.all(np.asarray(buf.truncated) == 1.0) and np.all(np.asarray(buf.terminated) == 0.0)


def test_buffer_samples_only_filled_part():
  buf = _fill(buffer_lib.init(100, 2, 1), [10.0, 11.0, 12.0])
  b = buffer_lib.sample(buf, jax.random.PRNGKey(0), 1000)
  assert set(np.unique(np.asarray(b.reward)).tolist()) == {10.0, 11.0, 12.0}
  np.testing.assert_array_equal(np.asarray(b.obs[:, 0]), np.asarray(b.reward))
  np.testing.assert_array_equal(np.asarray(b.next_obs[:, 0]), np.asarray(b.reward) + 0.5)


# ----------------------------------------------------------------------------------------------
# Known Q values: one program, three chains (vmap over conditions)
# ----------------------------------------------------------------------------------------------


GAMMA = 0.9


@pytest.fixture(scope="module")
def chain_run():
  env = probe_envs.DiscountedChain(length=5)
  cfg = TD3Config(total_steps=3000, start_steps=200, eval_every=1000, eval_episodes=1,
                  hidden_sizes=(32, 32), batch_size=64)
  train = td3_lib.make_train(cfg, env)
  base = env.default_params
  # 0: one-step episodes, constant reward 2, a natural ending: Q = 2
  # 1: length 5, time limit bootstrapped (infinite bootstrap): Q = 1 / (1 - gamma) everywhere
  # 2: length 5, time limit terminal: Q(t) = (1 - gamma^(5 - t)) / (1 - gamma)
  tp = base.replace(length=jnp.array([1.0, 5.0, 5.0]), terminal=jnp.array([1.0, 0.0, 0.0]),
                    reward=jnp.array([2.0, 1.0, 1.0]), action_scale=jnp.ones(3))
  ap = td3_lib.agent_params(cfg, infinite_bootstrap=jnp.array([0.0, 1.0, 0.0]),
                            discount=jnp.full(3, GAMMA), tau=jnp.full(3, 0.05))
  out = jax.jit(jax.vmap(train, in_axes=(None, 0, 0, 0)))(jax.random.PRNGKey(0), tp, tp, ap)
  return train.td3, out


def _q(td3, out, cond, obs, action):
  critic = jax.tree.map(lambda x: x[cond], out.state.agent.critic)
  obs = jnp.asarray(obs, jnp.float32)[:, None]
  return [np.asarray(q) for q in td3.nets.q(critic, obs, jnp.full(obs.shape, action))]


@pytest.mark.parametrize("action", [-0.7, 0.0, 0.9])
def test_q_constant_reward_one_step(chain_run, action):
  td3, out = chain_run
  for q in _q(td3, out, 0, [0.0], action):
    np.testing.assert_allclose(q, 2.0, atol=0.05)


def test_q_discounted_chain_with_and_without_bootstrap(chain_run):
  td3, out = chain_run
  t = np.arange(5)
  for action in (-0.5, 0.5):
    for q in _q(td3, out, 1, t / 5, action):       # bootstrapped: the infinite sum
      np.testing.assert_allclose(q, 1 / (1 - GAMMA), rtol=0.05)
    expected = (1 - GAMMA ** (5 - t)) / (1 - GAMMA)
    for q in _q(td3, out, 2, t / 5, action):       # terminal time limit: the finite sum
      np.testing.assert_allclose(q, expected, rtol=0.05, atol=0.1)


# ----------------------------------------------------------------------------------------------
# Point mass: vmap(train)(keys)[i] == train(keys[i]); learning; the start phase
# ----------------------------------------------------------------------------------------------

PM_CFG = TD3Config(total_steps=3000, start_steps=500, eval_every=500, eval_episodes=8,
                   hidden_sizes=(64, 64))


@pytest.fixture(scope="module")
def point_mass():
  env = probe_envs.PointMass()
  train = td3_lib.make_train(PM_CFG, env)
  keys = jax.random.split(jax.random.PRNGKey(42), 3)
  batched = jax.jit(jax.vmap(train))(keys)
  single = jax.jit(train)(keys[1])
  return train.td3, keys, batched, single


def test_vmap_over_seeds_equals_single_seed(point_mass):
  _, _, batched, single = point_mass
  for k in single.metrics:
    np.testing.assert_allclose(batched.metrics[k][1], single.metrics[k], rtol=1e-5, atol=1e-5,
                               err_msg=k)
  for x, y in zip(jax.tree.leaves(batched.state.agent.actor), jax.tree.leaves(single.state.agent.actor)):
    np.testing.assert_allclose(x[1], y, rtol=1e-5, atol=1e-5)
  # and the seeds differ from each other
  assert not np.allclose(batched.metrics["test_return"][0], batched.metrics["test_return"][2])


def test_point_mass_learns(point_mass):
  _, _, batched, _ = point_mass
  ret = np.asarray(batched.metrics["test_return"])        # [seed, eval]
  start = ret[:, :2].mean()                                # evaluations before any update
  final = ret[:, -2:].mean()
  assert start < -25.0, ret
  assert final > -12.0 and final > start + 20.0, ret


def test_start_phase_has_no_updates(point_mass):
  td3, _, batched, _ = point_mass
  m = batched.metrics
  steps = np.asarray(m["env_steps"][0])
  np.testing.assert_array_equal(steps, np.arange(0, 3001, 500))
  in_start = steps <= PM_CFG.start_steps
  assert np.all(np.isnan(np.asarray(m["critic_loss"])[:, in_start]))
  assert np.all(np.isfinite(np.asarray(m["critic_loss"])[:, ~in_start]))
  n_updates = np.asarray(batched.state.agent.n_updates)
  np.testing.assert_array_equal(n_updates, PM_CFG.total_steps - PM_CFG.start_steps)


@pytest.mark.parametrize("k", [1, 2, 4])
def test_action_repeat_takes_one_gradient_step_per_k_env_steps(k):
  """An env whose agent step is k env steps (EnvConfig.action_repeat; here a probe env that says
  so): the budget and the evaluation grid stay in env steps, the agent takes total/k steps, and
  the critic is updated once per agent step after the start phase: 1/k the gradient steps."""

  class Repeated(probe_envs.ConstantReward):
    action_repeat = k

  cfg = TD3Config(total_steps=800, start_steps=160, eval_every=160, eval_episodes=1,
                  hidden_sizes=(4,), batch_size=4)
  train = td3_lib.make_train(cfg, Repeated())
  out = jax.jit(train)(jax.random.PRNGKey(0))
  np.testing.assert_array_equal(np.asarray(out.metrics["env_steps"]), np.arange(0, 801, 160))
  assert int(out.state.agent_steps) == 800 // k
  assert int(out.state.buffer.size) == 800 // k
  assert int(out.state.agent.n_updates) == (800 - 160) // k
  m = out.metrics                              # no updates before the start phase ends
  assert np.all(np.isnan(np.asarray(m["critic_loss"])[:2]))
  assert np.all(np.isfinite(np.asarray(m["critic_loss"])[2:]))


def test_start_phase_stays_a_branch_under_vmap():
  """The start-phase lax.cond has an unbatched predicate, so vmap keeps it a conditional."""
  env = probe_envs.PointMass()
  td3 = td3_lib.TD3(TD3Config(total_steps=100, start_steps=20, eval_every=100, eval_episodes=1,
                              hidden_sizes=(4,)), env)
  state = jax.eval_shape(jax.vmap(td3.init), jax.random.split(jax.random.PRNGKey(0), 2))
  f = jax.jit(jax.vmap(td3.run_chunk, in_axes=(0, None)))
  hlo = f.lower(state, jnp.int32(0)).as_text()
  assert "stablehlo.if" in hlo or "stablehlo.case" in hlo


# ----------------------------------------------------------------------------------------------
# Configuration errors
# ----------------------------------------------------------------------------------------------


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


def test_step_counts_must_fit_policy_freq():
  with pytest.raises(ValueError, match="policy_freq"):
    td3_lib.TD3(TD3Config(total_steps=1000, start_steps=101, eval_every=500),
                probe_envs.PointMass())


# ----------------------------------------------------------------------------------------------
# Checkpoints and resume (host runner)
# ----------------------------------------------------------------------------------------------

RUN_CFG = TD3Config(total_steps=800, start_steps=200, eval_every=200, eval_episodes=2,
                    hidden_sizes=(16, 16))
RUN_KW = dict(seeds=[0, 1], conditions=[{"action_scale": 1.0}, {"action_scale": 0.5}],
              segment_evals=1, log=None)


def _tree_equal(a, b):
  la, lb = jax.tree.leaves(a), jax.tree.leaves(b)
  return len(la) == len(lb) and all(np.array_equal(np.asarray(x), np.asarray(y))
                                    for x, y in zip(la, lb))


def test_checkpoint_round_trip_is_exact(tmp_path):
  env, prog = runner.get_program("probe:point_mass", None, RUN_CFG)
  tp, _, _ = runner.condition_params(env, RUN_CFG, None, RUN_KW["conditions"])
  keys = jnp.stack([jax.random.PRNGKey(s) for s in RUN_KW["seeds"]])
  state = prog.init(keys, tp)
  state = state.replace(agent=state.agent.replace(
      actor=jax.tree.map(lambda x: x + 0.123, state.agent.actor)))
  mngr = runner._manager(str(tmp_path))
  runner.save_checkpoint(mngr, 7, state, {"periods_done": 7, "rows": []})
  restored, meta = runner.restore_checkpoint(mngr, 7, jax.eval_shape(lambda: state))
  assert meta["periods_done"] == 7
  assert jax.tree.structure(restored) == jax.tree.structure(state)
  assert _tree_equal(restored, state)
  agent, _ = runner.restore_checkpoint(mngr, 7, state, agent_only=True)
  assert _tree_equal(agent, state.agent)


def test_resume_equals_uninterrupted_run(tmp_path):
  full = runner.train_run("probe:point_mass", RUN_CFG, run_dir=str(tmp_path / "a"), **RUN_KW)
  part = runner.train_run("probe:point_mass", RUN_CFG, run_dir=str(tmp_path / "b"),
                          max_periods=2, **RUN_KW)
  assert not part.finished and part.periods_done == 2
  rest = runner.train_run("probe:point_mass", RUN_CFG, run_dir=str(tmp_path / "b"), **RUN_KW)
  assert full.finished and rest.finished
  assert _tree_equal(full.state, rest.state)
  assert full.curves.equals(rest.curves)
  # the run folder a person uses
  import pandas as pd
  df = pd.read_csv(tmp_path / "b" / "curves.csv")
  assert len(df) == 2 * 2 * (RUN_CFG.total_steps // RUN_CFG.eval_every + 1)
  assert {"seed", "env_steps", "test_return", "test_length", "condition"} <= set(df.columns)
  assert (tmp_path / "b" / "curves.png").stat().st_size > 1000
  assert (tmp_path / "b" / "config.json").exists()
  # a different run in the same folder is refused, not silently mixed
  with pytest.raises(ValueError, match="different run"):
    runner.train_run("probe:point_mass", RUN_CFG, run_dir=str(tmp_path / "b"),
                     **{**RUN_KW, "seeds": [0, 2]})


# ----------------------------------------------------------------------------------------------
# The real Hopper
# ----------------------------------------------------------------------------------------------


def test_hopper_learns():
  """The CPU main job's settings on the MJX Hopper (2 seeds, 20k env steps, 64-64 networks)
  beat the random start: the issue's learning check on a robot in CI (about 2.5 min on a
  2-core CPU, two thirds of it compiling; not marked slow since that is under 3 min)."""
  envdesign_jax = pytest.importorskip("envdesign_jax")
  if not hasattr(envdesign_jax, "make"):
    pytest.skip("envdesign_jax.make not available")
  env = envdesign_jax.make("hopper")
  cfg = TD3Config(total_steps=20_000, start_steps=2_000, eval_every=2_000, eval_episodes=5,
                  hidden_sizes=(64, 64))
  train = td3_lib.make_train(cfg, env)
  keys = jnp.stack([jax.random.PRNGKey(0), jax.random.PRNGKey(1)])
  out = jax.jit(jax.vmap(train))(keys)
  ret = np.asarray(out.metrics["test_return"])
  assert ret[:, -3:].mean() > ret[:, :2].mean() + 50.0, ret


def test_cli_and_cross_evaluation(tmp_path, capsys):
  """The command line trains the same program (shared compile) and evaluate_run tests the
  checkpointed policies on another factor value."""
  from envdesign_jax import train as cli
  run_dir = str(tmp_path / "cli")
  argv = ["--robot", "probe:point_mass", "--steps", "800", "--start-steps", "200",
          "--eval-every", "200", "--eval-episodes", "2", "--hidden", "16,16", "--seeds", "2",
          "--condition", "action_scale=1.0", "--condition", "action_scale=0.5",
          "--segment-evals", "1", "--run-dir", run_dir, "--jax-cache", ""]
  assert cli.main(argv) == 0
  assert "final test return" in capsys.readouterr().out
  df = runner.evaluate_run(run_dir, n_episodes=3, action_scale=0.25)
  assert len(df) == 4 and set(df.seed) == {0, 1}
  assert np.all(np.isfinite(df.test_return)) and np.all(df.test_length == 50)


def test_representation_from_a_run_folder(tmp_path):
  """--representation RUN_DIR:SEED trains a new agent on the frozen actor of a trained run; the
  run records the source pinned to its checkpoint, and a bad seed is named."""
  import json
  from envdesign_jax import train as cli
  base = ["--robot", "probe:point_mass", "--steps", "400", "--start-steps", "100",
          "--eval-every", "200", "--eval-episodes", "2", "--hidden", "8", "--jax-cache", ""]
  src = str(tmp_path / "src")
  assert cli.main(base + ["--seeds", "2", "--run-dir", src, "--no-checkpoint-buffer"]) == 0
  new = str(tmp_path / "new")
  assert cli.main(base + ["--seeds", "1", "--run-dir", new, "--no-checkpoint",
                          "--representation", f"{src}:1"]) == 0
  rec = json.load(open(f"{new}/config.json"))["representation"]
  assert rec == f"{os.path.abspath(src)}:1@2"
  # the new agent's actor reads the 8 frozen features, not the 2-d observation
  env, prog = runner.get_program("probe:point_mass", None, prog_config(new), representation=rec)
  assert prog.td3.nets.init(jax.random.PRNGKey(0))[0]["params"]["Dense_0"]["kernel"].shape[0] == 8
  assert cli.main(base + ["--seeds", "1", "--run-dir", str(tmp_path / "bad"),
                          "--representation", f"{src}:5"]) == 2


def prog_config(run_dir):
  import json
  return TD3Config.from_dict(json.load(open(f"{run_dir}/config.json"))["td3"])
