"""The PyBullet original drawn beside the port: the original (envdesign_jax.parity.bridge) set to
the port episode's initial state and stepped with the port's actions (open loop) or by the same
policy on its own observations (closed loop), drawn by
pybullet's TinyRenderer (getCameraImage, headless) with a camera following the torso, as
envdesign_jax.render draws the port. Where the two films part, the physics differ."""
from __future__ import annotations

import numpy as np

from envdesign_jax.parity import bridge
from envdesign_jax.parity.convert import from_mujoco

FOV = 45.0            # MuJoCo's default free-camera fovy, so both views frame alike


def _draw(env, width: int, height: int, distance: float, pitch: float) -> np.ndarray:
  p, r = env._p, env.robot
  target = r.robot_body.current_position()
  view = p.computeViewMatrixFromYawPitchRoll(cameraTargetPosition=list(target),
                                             distance=distance, yaw=0.0, pitch=pitch, roll=0.0,
                                             upAxisIndex=2)
  proj = p.computeProjectionMatrixFOV(fov=FOV, aspect=width / height, nearVal=0.05, farVal=100.0)
  _, _, rgba, _, _ = p.getCameraImage(width, height, view, proj, renderer=p.ER_TINY_RENDERER)
  return np.asarray(rgba, np.uint8).reshape(height, width, 4)[..., :3].copy()


def bullet_frames(robot: str, episode, width: int = 480, height: int = 360,
                  distance: float = 3.5, pitch: float = -12.0, act=None) -> list[np.ndarray]:
  """One frame per state of the original from ``episode``'s initial state (render.Episode: the
  port's initial qpos/qvel and its clipped actions): the initial state, then after each action.
  Without ``act`` the original replays the port's actions (open loop: small physics differences
  grow); with ``act`` (obs -> action) the policy drives the original from its own observations
  (closed loop) for as many steps, the first action the port's, stopping where the original
  ends the episode. The original has its default options and factors: check a policy's with
  render.check_side_by_side first."""
  env = bridge.load_original(robot)
  bridge.set_state(env, from_mujoco(robot, episode.qpos[0], episode.qvel[0],
                                    like=bridge.get_state(env)), bookkeeping=False)
  frames = [_draw(env, width, height, distance, pitch)]
  a = episode.actions[0]
  for i in range(len(episode.actions)):
    obs, _, done, _ = bridge.step(env, a)
    frames.append(_draw(env, width, height, distance, pitch))
    if act is not None and done:
      break
    if i + 1 < len(episode.actions):
      a = (episode.actions[i + 1] if act is None else
           np.clip(np.asarray(act(obs.astype(np.float32))), -1.0, 1.0))
  env.close()
  return frames


def side_by_side(left, right, gap: int = 8) -> list[np.ndarray]:
  """Frames of ``left`` and ``right`` next to each other (the shorter film's last frame held),
  a white gap between them."""
  n = max(len(left), len(right))
  out = []
  for i in range(n):
    a, b = left[min(i, len(left) - 1)], right[min(i, len(right) - 1)]
    h = max(a.shape[0], b.shape[0])
    pad = lambda x: np.pad(x, ((0, h - x.shape[0]), (0, 0), (0, 0)))
    out.append(np.concatenate([pad(a), np.full((h, gap, 3), 255, np.uint8), pad(b)], axis=1))
  return out
