"""One locomotion env behind gymnasium's ``Env``: numpy in and out, the port's own endings.

The env ends episodes itself: ``terminated`` at a fall (or a non-finite action or state),
``truncated`` at its time limit (``episode_length`` env steps, 1000 as in the originals;
``episode_length / action_repeat`` agent steps). The ids are registered without gymnasium's
``max_episode_steps``, so no TimeLimit wrapper counts the limit a second time.
"""
from __future__ import annotations

from typing import Any

import gymnasium
import jax.numpy as jnp
import mujoco

from envdesign_jax.env.locomotion import make
from envdesign_jax.gymnasium_env import programs as P
from envdesign_jax.render import Camera, camera_distance, render_model


class LocomotionGymEnv(gymnasium.Env):
  """``gymnasium.make("envdesign_jax/HopperBulletEnv-v0", kappa=0.5, ...)``: the robot's port
  made with ``envdesign_jax.make(robot, **factors)`` (the same option names and range checks).

  reset(seed=s) draws the episode's jax key from the env's ``np_random`` (seeded by s); step
  returns (obs float32 [obs_size], reward float, terminated, truncated, info) with info the step's
  reward terms and ``nonfinite_action``, as floats. render_mode="rgb_array" draws the state as
  envdesign_jax.render's videos do (its render_model, Camera and camera_distance) with
  ``mujoco.Renderer`` (a headless machine needs MUJOCO_GL=egl or osmesa set before
  mujoco is first imported).
  """

  metadata = {"render_modes": ["rgb_array"], "render_fps": 60}

  def __init__(self, robot: str, render_mode: str | None = None, width: int = 480,
               height: int = 480, **factors):
    if render_mode not in (None, "rgb_array"):
      raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
    self.locomotion = make(robot, **factors)      # validates every factor
    self.params = self.locomotion.params
    self.robot = self.locomotion.spec.name
    self._programs = P.programs(self.locomotion.config)
    self.observation_space = P.observation_space(self.locomotion)
    self.action_space = P.action_space(self.locomotion)
    agent_dt = self.locomotion.control_dt * self.locomotion.action_repeat
    self.metadata = {**self.metadata, "render_fps": int(round(1.0 / agent_dt))}
    self.render_mode = render_mode
    self.width, self.height = int(width), int(height)
    self._state = None
    self._renderer = self._mj_data = self._camera = self._draw_model = None

  def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
    super().reset(seed=seed)
    if options:
      raise ValueError(f"reset takes no options, got {sorted(options)}")
    self._state = self._programs.reset(self.params, P.rng_key(self.np_random))
    return P.fresh_copy(self._state.obs), {}

  def step(self, action):
    if self._state is None:
      raise RuntimeError("call reset() before step()")
    a = P.check_actions(action, self.action_space.shape, self.robot)
    self._state = self._programs.step(self.params, self._state, jnp.asarray(a))
    s = P.fresh_copy((self._state.obs, self._state.reward, self._state.terminated,
                      self._state.truncated, self._state.info))
    obs, rew, term, trunc, info = s
    return (obs, float(rew), bool(term > 0), bool(trunc > 0),
            {k: float(v) for k, v in info.items()})

  def render(self):
    if self.render_mode is None:
      gymnasium.logger.warn("render() was called without a render_mode: make the env with "
                            "render_mode='rgb_array'")
      return None
    if self._state is None:
      raise RuntimeError("call reset() before render()")
    if self._renderer is None:
      self._renderer, self._mj_data, self._camera = self._open_renderer()
    d = self._mj_data
    d.qpos[:], d.qvel[:] = P.fresh_copy((self._state.data.qpos, self._state.data.qvel))
    mujoco.mj_forward(self._draw_model, d)
    self._renderer.update_scene(d, camera=self._camera.cam)
    return self._renderer.render().copy()

  def _open_renderer(self):
    # envdesign_jax.render's drawing model (checkered floor, same qpos layout) and camera
    # tracking the torso's subtree, as the videos draw the port
    self._draw_model = render_model(self.robot)
    try:
      renderer = mujoco.Renderer(self._draw_model, self.height, self.width)
    except Exception as err:  # mujoco raises several kinds when no OpenGL context can be made
      raise RuntimeError(
          f"render_mode='rgb_array' needs an OpenGL context, and mujoco could not make one "
          f"({type(err).__name__}: {err}); on a machine without a display set MUJOCO_GL=egl "
          f"(or osmesa) in the environment before mujoco is first imported") from err
    camera = Camera(self._draw_model, distance=camera_distance(self._draw_model))
    return renderer, mujoco.MjData(self._draw_model), camera

  def close(self):
    if self._renderer is not None:
      self._renderer.close()
      self._renderer = None
