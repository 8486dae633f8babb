"""The MJX env (env/locomotion.py): sizes, purity, the alive rules and resets in the env,
stability, endings, the state-feature options, action repeat, the public hooks, bad input."""
import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envdesign_jax as E
from envdesign_jax import reward

B = 4  # one batch size for every compiled program (each new shape is a new compile)
ROBOTS = ["hopper", "walker2d", "halfcheetah", "ant", "humanoid"]
DIMS = {"hopper": (15, 3), "walker2d": (22, 6), "halfcheetah": (26, 6), "ant": (28, 8),
        "humanoid": (44, 17)}


@functools.cache
def compiled(robot):
  """One env and its jitted, vmapped reset/step/rollout per robot, shared by every test."""
  env = E.make(robot)
  reset = jax.jit(jax.vmap(env.reset_state))
  step = jax.jit(jax.vmap(env.step_state))

  @functools.partial(jax.jit, static_argnums=3)
  def rollout(params, state, keys, n):
    """n random-action steps; slot i draws its actions from keys[i]."""
    def body(s, t):
      ks = jax.vmap(lambda k: jax.random.fold_in(k, t))(keys)
      a = jax.vmap(lambda k: jax.random.uniform(k, (env.action_size,), minval=-1, maxval=1))(ks)
      s2 = jax.vmap(env.step_state)(params, s, a)
      return s2, (s2.obs, s2.reward, s2.terminated, s2.info, s2.data.qpos)
    return jax.lax.scan(body, state, jnp.arange(n))

  return env, reset, step, rollout


def batch_params(env, n):
  return jax.tree.map(lambda x: jnp.broadcast_to(x, (n,)), env.default_params)


@pytest.mark.parametrize("robot", ROBOTS)
def test_dimensions(robot):
  env, reset, _, _ = compiled(robot)
  assert (env.observation_size, env.action_size) == DIMS[robot]
  s = reset(batch_params(env, B), jax.random.split(jax.random.PRNGKey(0), B))
  assert s.obs.shape == (B, DIMS[robot][0])


@pytest.mark.parametrize("robot", ROBOTS)
def test_random_rollout_finite_deterministic_reward_is_sum(robot):
  """1000 random-action steps stay finite; the same key gives the same rollout; r = sum(terms)."""
  env, reset, _, rollout = compiled(robot)
  n = B
  params = batch_params(env, n)
  k0, k1 = jax.random.PRNGKey(1), jax.random.PRNGKey(2)
  keys = jnp.stack([k0, k0, k1, k1])         # slots 0, 1 share a key; slots 2, 3 share another
  s0 = reset(params, keys)
  _, (obs, rew, term, info, qpos) = rollout(params, s0, keys, 1000)
  assert np.all(np.isfinite(np.asarray(qpos)))
  assert np.all(np.isfinite(np.asarray(obs))) and np.all(np.abs(np.asarray(obs)) <= 5.0)
  total = sum(np.asarray(info[k], np.float64) for k in reward.TERMS)
  np.testing.assert_allclose(np.asarray(rew), total, rtol=1e-5, atol=1e-5)
  obs = np.asarray(obs)
  np.testing.assert_array_equal(obs[:, 0], obs[:, 1])    # same key, same rollout
  np.testing.assert_array_equal(obs[:, 2], obs[:, 3])
  assert not np.allclose(obs[:, 0], obs[:, 2])           # another key, another rollout
  if robot == "halfcheetah":
    assert not np.any(np.asarray(term)), "HalfCheetah never terminates"


@pytest.mark.parametrize("robot", ["hopper", "ant"])
def test_reset_in_range_and_root_fixed(robot):
  env, reset, _, _ = compiled(robot)
  n = 256
  s = reset(batch_params(env, n), jax.random.split(jax.random.PRNGKey(3), n))
  m = env.model
  q = np.asarray(s.data.qpos)[:, m.act_qpos]
  assert q.min() >= -0.1 and q.max() <= 0.1
  assert q.min() < -0.09 and q.max() > 0.09, "samples should fill U(-0.1, 0.1)"
  root = np.delete(np.asarray(s.data.qpos), m.act_qpos, axis=1)
  np.testing.assert_allclose(root, np.broadcast_to(m.mj.qpos0[np.setdiff1d(
      np.arange(m.mj.nq), m.act_qpos)], root.shape), atol=1e-7)
  assert np.all(np.asarray(s.data.qvel) == 0)
  # right after reset the contact flags are 0 and the height term is 0
  nf = len(env.spec.feet)
  assert np.all(np.asarray(s.obs)[:, -nf:] == 0) and np.allclose(np.asarray(s.obs)[:, 0], 0)


def test_kappa_spreads_over_joint_ranges():
  env, reset, _, _ = compiled("hopper")
  n = 256
  params = batch_params(env, n).replace(kappa=jnp.ones((n,)))
  s = reset(params, jax.random.split(jax.random.PRNGKey(4), n))
  q = np.asarray(s.data.qpos)[:, env.model.act_qpos]
  lo, hi = env.model.act_lo, env.model.act_hi
  assert np.all(q >= lo - 1e-6) and np.all(q <= hi + 1e-6)
  assert np.all(q.min(0) < lo + 0.1 * (hi - lo)) and np.all(q.max(0) > hi - 0.1 * (hi - lo))


def test_jit_vmap_over_params_and_keys():
  env, reset, step, _ = compiled("hopper")
  n = B
  params = batch_params(env, n).replace(torque_scale=jnp.array([0.5, 1.0, 2.0, 1.0]))
  key = jax.random.PRNGKey(5)
  s = reset(params, jnp.stack([key] * n))        # same key: same initial state in each slot
  a = jnp.ones((n, env.action_size))
  s1 = step(params, s, a)
  dq = np.asarray(s1.data.qvel)[:, env.model.act_dof]
  # identical states, torque scaled 0.5 / 1 / 2: the joint speed changes differ
  assert not np.allclose(dq[0], dq[1]) and not np.allclose(dq[1], dq[2])
  # torque scale 2 doubles the applied torque (and 0.5 halves it): the motors' joint forces
  tau = np.asarray(s1.data.qfrc_actuator)[:, env.model.act_dof]
  np.testing.assert_allclose(tau[1], 75.0 * np.ones(3), rtol=1e-6)
  np.testing.assert_allclose(tau[2], 2 * tau[1], rtol=1e-6)
  np.testing.assert_allclose(tau[0], 0.5 * tau[1], rtol=1e-6)
  # slots with equal inputs give equal outputs: nothing leaks across the batch
  np.testing.assert_array_equal(np.asarray(s1.obs)[1], np.asarray(s1.obs)[3])


def test_hopper_pitched_torso_terminates_and_pays_minus_one():
  env, reset, step, _ = compiled("hopper")
  params = batch_params(env, B)
  s = reset(params, jax.random.split(jax.random.PRNGKey(6), B))
  # torso pitched by 1.2 rad (ignore3), lifted 1 m (ignore2) so that nothing touches the floor
  qpos = s.data.qpos.at[:, 2].set(jnp.array([1.2, 0.0, -1.2, 0.0])).at[:, 1].set(1.0)
  s = s.replace(data=s.data.replace(qpos=qpos))
  s1 = step(params, s, jnp.zeros((B, env.action_size)))
  np.testing.assert_array_equal(np.asarray(s1.terminated), [1.0, 0.0, 1.0, 0.0])
  np.testing.assert_array_equal(np.asarray(s1.info["alive"]), [-1.0, 1.0, -1.0, 1.0])
  assert float(s1.truncated[0]) == 0.0


def test_halfcheetah_knee_contact_pays_minus_one_but_never_terminates():
  env, reset, _, rollout = compiled("halfcheetah")    # reuses the rollout program
  params = batch_params(env, B)
  keys = jax.random.split(jax.random.PRNGKey(7), B)
  s = reset(params, keys)
  s = s.replace(feet_contact=s.feet_contact.at[0, 1].set(1.0))   # slot 0: fshin touched last step
  _, (obs, _, term, info, _) = rollout(params, s, keys, 1000)
  assert float(info["alive"][0, 0]) == -1.0 and float(info["alive"][0, 1]) == 1.0
  assert float(obs[0, 0, -5]) == 1.0, "the observation shows last step's flags (one-step lag)"
  assert not np.any(np.asarray(term))


def test_survival_bonus_and_humanoid_default():
  assert float(E.make("humanoid").default_params.survival_bonus) == 2.0
  env, reset, step, _ = compiled("hopper")
  params = batch_params(env, B).replace(survival_bonus=jnp.array([5.0, 0.0, 1.0, 5.0]))
  s = reset(params, jax.random.split(jax.random.PRNGKey(8), B))
  s1 = step(params, s, jnp.zeros((B, 3)))
  # bonus 5 pays 5 per alive step; a test env without the bonus (0) pays 0
  np.testing.assert_array_equal(np.asarray(s1.info["alive"]), [5.0, 0.0, 1.0, 5.0])


def test_time_limit_truncates_and_autoreset_keeps_true_next_obs():
  env = E.make("hopper", episode_length=2)
  p = env.default_params
  s = env.reset_state(p, jax.random.PRNGKey(10))
  f = jax.jit(env.autoreset_step)
  s, tr = f(p, s, jnp.zeros(3))
  assert int(s.t) == 1 and float(tr.truncated) == 0.0
  s, tr = f(p, s, jnp.zeros(3))
  assert float(tr.truncated) == 1.0 and float(tr.terminated) == 0.0 and int(s.t) == 0
  assert not np.allclose(np.asarray(tr.obs), np.asarray(s.obs))   # tr.obs is the pre-reset obs
  assert np.allclose(np.asarray(s.obs)[0], 0.0)                   # s is a fresh episode


def test_nonfinite_action_ends_episode_without_touching_physics():
  env, reset, step, _ = compiled("hopper")
  params = batch_params(env, B)
  s = reset(params, jax.random.split(jax.random.PRNGKey(11), B))
  s1 = step(params, s, jnp.zeros((B, 3)).at[0, 1].set(jnp.nan))
  assert float(s1.terminated[0]) == 1.0 and float(s1.info["nonfinite_action"][0]) == 1.0
  assert float(s1.reward[0]) == 0.0
  np.testing.assert_array_equal(np.asarray(s1.data.qpos)[0], np.asarray(s.data.qpos)[0])
  np.testing.assert_array_equal(np.asarray(s1.obs)[0], np.asarray(s.obs)[0])
  assert float(s1.terminated[1]) == 0.0 and not np.allclose(s1.data.qpos[1], s.data.qpos[1])


def test_bad_inputs_raise_clear_errors():
  with pytest.raises(ValueError, match="known robots: ant, halfcheetah, hopper, humanoid"):
    E.make("cheetah")
  with pytest.raises(ValueError, match=r"kappa must be a number in \[0, 1\], got 1.5"):
    E.make("hopper", kappa=1.5)
  with pytest.raises(ValueError, match="torque_scale must be"):
    E.make("hopper", torque_scale=0.0)
  with pytest.raises(ValueError, match="unknown env option"):
    E.make("hopper", kapa=0.1)
  env = E.make("hopper")
  s = env.reset_state(env.default_params, jax.random.PRNGKey(0))
  with pytest.raises(ValueError, match=r"action must have shape \(3,\), got \(4,\)"):
    env.step_state(env.default_params, s, jnp.zeros(4))


def test_state_features_contacts_off_and_joint_positions():
  """Removing contacts shrinks the observation by the feet; joint positions append, per actuated
  joint, its anchor minus the torso COM (checked against MuJoCo's own CPU kinematics, float64)."""
  import mujoco
  env = E.make("walker2d", contacts=False, joint_positions=True)
  assert env.observation_size == 22 - 2 + 3 * 6
  s = jax.jit(env.reset_state)(env.default_params, jax.random.PRNGKey(12))
  assert s.obs.shape == (env.observation_size,)
  m = env.model
  d = mujoco.MjData(m.mj)
  d.qpos[:] = np.asarray(s.data.qpos, np.float64)
  mujoco.mj_kinematics(m.mj, d)
  want = (d.xanchor[m.act_jnt] - d.xipos[m.torso]).reshape(-1)
  np.testing.assert_allclose(np.asarray(s.obs)[20:], want, atol=1e-5)
  base = E.make("walker2d")   # same reset key: the first 20 entries do not depend on the options
  s0 = jax.jit(base.reset_state)(base.default_params, jax.random.PRNGKey(12))
  np.testing.assert_allclose(np.asarray(s.obs)[:20], np.asarray(s0.obs)[:20], atol=1e-6)
  with pytest.raises(ValueError, match="control must be one of"):
    E.make("hopper", control="position")


def test_action_repeat_holds_the_action_and_sums_rewards():
  """action_repeat=3: one agent step equals three env steps with the same action."""
  env1, reset, step, _ = compiled("hopper")
  env3 = E.make("hopper", action_repeat=3)
  step3 = jax.jit(jax.vmap(env3.step_state))
  params = batch_params(env1, B)
  s = reset(params, jax.random.split(jax.random.PRNGKey(13), B))
  a = jax.random.uniform(jax.random.PRNGKey(14), (B, 3), minval=-1, maxval=1)
  s3 = step3(params, s, a)
  s1, total = s, 0.0
  for _ in range(3):
    s1 = step(params, s1, a)
    total = total + np.asarray(s1.reward, np.float64)
  np.testing.assert_allclose(np.asarray(s3.obs), np.asarray(s1.obs), atol=1e-5)
  np.testing.assert_allclose(np.asarray(s3.reward), total, rtol=1e-5, atol=1e-5)
  np.testing.assert_array_equal(np.asarray(s3.t), 3)
  with pytest.raises(ValueError, match="action_repeat must be an int >= 1, got 0"):
    E.make("hopper", action_repeat=0)


def test_env_phase_option_appends_sin_cos_last():
  env = E.make("hopper", phase=True, phase_period=0.5)
  assert env.observation_size == 17
  p = env.default_params
  s = env.reset_state(p, jax.random.PRNGKey(0))
  np.testing.assert_allclose(np.asarray(s.obs)[-2:], [0.0, 1.0], atol=1e-7)   # phi = 0 at t = 0
  with pytest.raises(ValueError, match="phase_period must be"):
    E.make("hopper", phase=True, phase_period=0.0)


def test_public_hooks_compose_to_step_state_and_config_attributes():
  """physics() then step_from_data() is one env step (bit for bit); PD control refuses a
  step_from_data without the physics' costs; action_repeat and episode_length are attributes."""
  env = E.make("hopper")
  p = env.default_params
  s = env.reset_state(p, jax.random.PRNGKey(16))
  a = jnp.array([0.3, -0.7, 0.9], jnp.float32)

  def by_hooks(s, a):
    data, costs = env.physics(p, s.data, a)
    return env.step_from_data(p, s, data, a, costs)

  s1, s2 = jax.jit(env.step_state)(p, s, a), jax.jit(by_hooks)(s, a)
  for x, y in zip(jax.tree.leaves(s1), jax.tree.leaves(s2)):
    np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
  pd = E.make("hopper", control="pd", action_repeat=2, episode_length=50)
  assert (pd.action_repeat, pd.episode_length) == (2, 50)
  with pytest.raises(ValueError, match="needs the costs"):
    pd.step_from_data(p, s, s.data, a)
