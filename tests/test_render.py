"""envdesign_jax.render: MuJoCo's renderer on the port's model (headless, MUJOCO_GL=egl or
osmesa) draws frames that are not blank, in which the robot is seen and moves; the command writes
a file from an exported policy; the PyBullet original replays the port's actions beside it."""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envdesign_jax as E
from envdesign_jax import policy, render
from envdesign_jax.run.export import export_policy
from envdesign_jax.td3 import TD3Config
from envdesign_jax.td3.networks import Networks

W, H = 160, 120


@pytest.fixture(scope="module")
def episode():
  env = E.make("hopper")
  # a constant push: the hopper tips over within a few dozen steps
  ep = render.rollout(env, env.default_params, lambda obs: jnp.full((3,), 0.8), steps=25)
  return env, ep


def _robot_mask(frame):
  """Pixels of the robot's orange (render.ROBOT_RGBA) under any shading: red well above blue."""
  f = frame.astype(np.int32)
  return (f[..., 0] > f[..., 2] + 40) & (f[..., 0] > 60)


def test_frames_show_the_robot_moving(episode):
  _, ep = episode
  assert ep.qpos.shape[0] == len(ep.actions) + 1 >= 10
  # the torso moved in the simulation: its pitch (the hinge root joint) changed
  assert abs(ep.qpos[-1, 2] - ep.qpos[0, 2]) > 0.05
  frames = render.frames_from_qpos("hopper", ep.qpos[[0, -1]], W, H)
  assert [f.shape for f in frames] == [(H, W, 3)] * 2 and frames[0].dtype == np.uint8
  for f in frames:
    assert f.std() > 10                                  # not blank
    assert _robot_mask(f).mean() > 0.005                  # the robot is in view
  a, b = (_robot_mask(f) for f in frames)
  assert (a & b).sum() / (a | b).sum() < 0.7              # the robot's pixels moved
  assert np.abs(frames[0].astype(int) - frames[1]).mean() > 2


def test_render_command_from_an_exported_policy(tmp_path, capsys):
  env = E.make("hopper")
  cfg = TD3Config(hidden_sizes=(8,))
  nets = Networks(env.observation_size, env.action_size, cfg.hidden_sizes)
  actor = jax.tree.map(lambda x: x[None, None], nets.init(jax.random.PRNGKey(0))[0])
  record = {"robot": "hopper", "td3": cfg.to_dict(), "seeds": [3], "env_kwargs": {},
            "eval_kwargs": {}, "conditions": [{}], "eval_max_steps": 1000}
  export_policy(str(tmp_path), actor, record, env, 0)
  act, info = policy.load_policy(str(tmp_path))
  assert info["seed"] == 3 and info["observation_layout"][-1] == "contact.foot"
  obs = env.reset_state(env.default_params, jax.random.PRNGKey(0)).obs
  np.testing.assert_allclose(act(obs), nets.actor(jax.tree.map(lambda x: x[0, 0], actor), obs))
  out = tmp_path / "f.png"
  assert render.main([str(tmp_path), "--steps", "3", "--width", str(W), "--height", str(H),
                      "--out", str(out)]) == 0
  assert out.stat().st_size > 1000
  assert "4 frames of hopper seed 3" in capsys.readouterr().out      # the reset + 3 steps
  assert render.main([str(tmp_path), "--seed", "9", "--out", str(out)]) == 2


def test_side_by_side_with_the_pybullet_original(episode):
  pytest.importorskip("pybullet")
  from envdesign_jax.parity import video
  _, ep = episode
  b = video.bullet_frames("hopper", ep, W, H, distance=3.0)
  assert len(b) == len(ep.qpos) and b[0].shape == (H, W, 3)
  assert b[0].std() > 10 and np.abs(b[0].astype(int) - b[-1]).mean() > 1
  # closed loop: a policy drives the original from its own observations (here a constant one)
  seen = []
  c = video.bullet_frames("hopper", ep, W, H, act=lambda o: seen.append(o.shape) or np.zeros(3))
  assert 2 <= len(c) <= len(ep.qpos) and set(seen) == {(15,)}
  both = video.side_by_side([np.zeros((H, W, 3), np.uint8)] * 2, b[:3])
  assert len(both) == 3 and both[0].shape == (H, 2 * W + 8, 3)
  np.testing.assert_array_equal(both[2][:, W + 8:], b[2])


def test_side_by_side_refuses_a_policy_unlike_the_default_original():
  """The original is built with its defaults: a policy trained or tested with another control,
  torque scale, observation or action repeat is refused, naming the factor; the initial state
  (kappa, init_noise) and the reward (survival_bonus) may differ."""
  factors = {"torque_scale": 1.0, "init_noise": 0.10000000149, "kappa": 0.5,
             "survival_bonus": 2.0, "pd_kp": 5.0, "pd_kd": 0.5, "phase_period": 1.0}
  render.check_side_by_side({"env_kwargs": {}, "eval_factors": factors})
  render.check_side_by_side({"env_kwargs": {"episode_length": 200, "contacts": True},
                             "eval_factors": {**factors, "pd_kp": 9.0}})
  for kwargs, bad in (({"control": "pd"}, "env option control='pd'"),
                      ({"contacts": False}, "env option contacts=False"),
                      ({"phase": True}, "env option phase=True"),
                      ({"joint_positions": True}, "env option joint_positions=True"),
                      ({"action_repeat": 2}, "env option action_repeat=2"),
                      ({"torque_scale": 0.5}, "env option torque_scale=0.5")):
    with pytest.raises(ValueError, match=bad):
      render.check_side_by_side({"env_kwargs": kwargs, "eval_factors": factors})
  with pytest.raises(ValueError, match="test factor torque_scale=0.7"):
    render.check_side_by_side({"env_kwargs": {}, "eval_factors": {**factors, "torque_scale": 0.7}})
