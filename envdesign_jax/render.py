"""Videos of policies: the MJX port stepped by a policy, drawn by MuJoCo's own renderer
(mujoco.Renderer) on the port's model with a checkered floor and a camera tracking the torso::

    python -m envdesign_jax.render RUN_DIR [--seed S] [--condition C] [--steps N] --out FILE.mp4
    python -m envdesign_jax.render RUN_DIR --side-by-side --out both.mp4   # + the PyBullet original

``RUN_DIR`` holds an exported policy (policy/, written at the end of every train run). The frame
rate is the agent's control rate. Headless rendering needs an OpenGL backend: ``MUJOCO_GL=egl``
(envdesign_jax sets it when there is no display and MUJOCO_GL is unset, or ``disable`` where no
libEGL is found; Debian: libegl1 libegl-mesa0 libgl1-mesa-dri) or
``MUJOCO_GL=osmesa`` (libosmesa6); mp4 files are written by imageio with imageio-ffmpeg (the
``video`` extra). ``--side-by-side`` also renders the PyBullet original (pybullet's TinyRenderer,
headless) from the port's initial state, replaying the port's actions (or, with ``--closed-loop``,
driven by the same policy on its own observations; envdesign_jax.parity.video).
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import sys

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from envdesign_jax import policy as policy_lib
from envdesign_jax.factors import EnvConfig, EnvParams
from envdesign_jax.robots import get_robot

CHECKER = ((0.22, 0.30, 0.40), (0.36, 0.46, 0.56))   # floor squares, 1 m
ROBOT_RGBA = (0.88, 0.52, 0.20, 1.0)
# options and factors the side-by-side original may differ in: the initial state is copied
# (kappa, init_noise), the films do not show rewards (survival_bonus) nor last longer than the
# port's episode (episode_length), and the PD gains and phase period act only with control="pd"
# and phase=True, which are refused
SIDE_BY_SIDE_FREE = ("kappa", "init_noise", "survival_bonus", "episode_length", "pd_kp", "pd_kd",
                     "phase_period", "robot")


@dataclasses.dataclass
class Episode:
  """One rolled-out episode of the port: qpos [T+1, nq], qvel [T+1, nv] (the states shown, the
  first the reset state), actions [T, nu] (clipped to [-1, 1], as the env sees them), rewards
  [T], ended (terminated or truncated at the last step), control_dt (s per frame)."""

  qpos: np.ndarray
  qvel: np.ndarray
  actions: np.ndarray
  rewards: np.ndarray
  ended: bool
  control_dt: float


def render_model(robot: str) -> mujoco.MjModel:
  """The port's model of ``robot`` (assets/<robot>.xml) for drawing only: a 1 m checker texture
  on the floor, a skybox, a directional light (no shadows: at a grazing angle they streak) and
  one colour for the robot; the bodies, joints
  and qpos layout are the simulation model's."""
  spec = mujoco.MjSpec.from_file(get_robot(robot).asset_path)
  spec.add_texture(name="checker", type=mujoco.mjtTexture.mjTEXTURE_2D,
                   builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, rgb1=CHECKER[0], rgb2=CHECKER[1],
                   width=256, height=256, mark=mujoco.mjtMark.mjMARK_EDGE,
                   markrgb=(0.7, 0.7, 0.7))
  spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                   builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT, rgb1=(0.55, 0.7, 0.85),
                   rgb2=(0.1, 0.15, 0.25), width=256, height=256)
  mat = spec.add_material(name="checker", texrepeat=(1, 1), texuniform=True)
  mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "checker"
  for g in spec.geoms:
    if g.name == "floor":
      g.material = "checker"
    else:
      g.rgba = ROBOT_RGBA
  spec.worldbody.add_light(pos=(0, 0, 5), dir=(0.3, 0.3, -1), castshadow=False,
                           type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, diffuse=(0.6,) * 3)
  return spec.compile()


def rollout(env, params, act, steps: int | None = None, key_seed: int = 0) -> Episode:
  """``steps`` agent steps (default: the time limit) of deterministic policy ``act`` (obs ->
  action) on the port from ``env.reset_state(params, PRNGKey(key_seed))``, stopping at the
  first terminated/truncated step; one jitted env step per call, as run_episodes steps."""
  steps = steps or max(1, -(-int(env.episode_length) // int(env.action_repeat)))
  if steps < 1:
    raise ValueError(f"steps={steps}: an episode needs at least one step")
  step = jax.jit(lambda s: (lambda a: (env.step_state(params, s, a), a))(
      jnp.clip(act(s.obs), -1.0, 1.0)))
  s = jax.jit(env.reset_state)(params, jax.random.PRNGKey(key_seed))
  qpos, qvel, actions, rewards, ended = [s.data.qpos], [s.data.qvel], [], [], False
  for _ in range(steps):
    s, a = step(s)
    qpos.append(s.data.qpos)
    qvel.append(s.data.qvel)
    actions.append(a)
    rewards.append(s.reward)
    if bool((s.terminated + s.truncated) > 0):
      ended = True
      break
  g = lambda xs: np.asarray(jax.device_get(jnp.stack(xs)), np.float64)
  return Episode(g(qpos), g(qvel), g(actions), g(rewards), ended,
                 float(env.control_dt * env.action_repeat))


class Camera:
  """A MuJoCo tracking camera on the torso's subtree (the whole robot's centre of mass), seen
  from the side (azimuth 90: the +x direction of travel runs left to right)."""

  def __init__(self, model, body: str = "torso", distance: float = 3.5, elevation: float = -12.0,
               azimuth: float = 90.0):
    self.cam = mujoco.MjvCamera()
    self.cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    self.cam.trackbodyid = model.body(body).id
    self.cam.distance, self.cam.elevation, self.cam.azimuth = distance, elevation, azimuth


def camera_distance(model) -> float:
  """The camera's distance (m) to the tracked point: 2.2 x the model's extent, at least 2.5."""
  return max(2.5, 2.2 * float(model.stat.extent))


def frames_from_qpos(robot: str, qpos, width: int = 480, height: int = 360,
                     distance: float | None = None) -> list[np.ndarray]:
  """One RGB frame (uint8 [height, width, 3]) per row of ``qpos`` [T, nq] of the port's
  ``robot``, by mujoco.Renderer with the torso-tracking camera (default distance:
  camera_distance)."""
  model = render_model(robot)
  data = mujoco.MjData(model)
  qpos = np.asarray(qpos, np.float64)
  if qpos.ndim != 2 or qpos.shape[1] != model.nq:
    raise ValueError(f"qpos has shape {qpos.shape}: expected [T, {model.nq}] for {robot}")
  cam = Camera(model, distance=distance or camera_distance(model))
  frames = []
  with mujoco.Renderer(model, height, width) as r:
    for q in qpos:
      data.qpos[:] = q
      mujoco.mj_forward(model, data)
      r.update_scene(data, camera=cam.cam)
      frames.append(r.render().copy())
  return frames


def render_policy(run_dir: str, seed: int | None = None, condition: int | str = 0,
                  steps: int | None = None, width: int = 480, height: int = 360,
                  key_seed: int = 0):
  """(frames, episode, info): the exported policy of ``run_dir`` (envdesign_jax.policy) for one
  seed and condition, rolled out on its test env for up to ``steps`` agent steps and drawn."""
  act, info = policy_lib.load_policy(run_dir, condition, seed)
  env, params = policy_lib.policy_env(info)
  ep = rollout(env, params, act, steps, key_seed)
  return frames_from_qpos(info["robot"], ep.qpos, width, height), ep, info


def check_side_by_side(info: dict):
  """Raises a ValueError naming the first env option (info["env_kwargs"]) or test-env factor
  (info["eval_factors"]) of a policy (policy.load_policy's info) that the default PyBullet
  original (parity.bridge.load_original) does not have, but for SIDE_BY_SIDE_FREE."""
  defaults = {**dataclasses.asdict(EnvConfig()),
              **{f.name: f.default for f in dataclasses.fields(EnvParams)}}
  held = {"action_repeat": info["action_repeat"]} if info.get("action_repeat") else {}
  for what, values in (("env option", {**info["env_kwargs"], **held}),
                       ("test factor", info["eval_factors"])):
    for k, v in values.items():
      d = defaults.get(k, v)
      same = v == d or (type(v) in (int, float) and type(d) in (int, float) and
                        math.isclose(v, d, rel_tol=1e-6))      # float32 round trips
      if k not in SIDE_BY_SIDE_FREE and not same:
        raise ValueError(f"--side-by-side: the policy's {what} {k}={v!r} differs from the "
                         f"PyBullet original's {defaults[k]!r}; the original has only its "
                         f"defaults (free: {', '.join(SIDE_BY_SIDE_FREE[:-1])})")


def write_video(path: str, frames, fps: float):
  """An mp4 (or gif) of ``frames`` by imageio (+ imageio-ffmpeg for mp4); a .png path writes
  the middle frame."""
  # imageio: the optional "video" extra, imported only when a file is written
  try:
    import imageio.v2 as imageio
  except ImportError as e:
    raise ValueError("writing videos needs imageio: pip install -e '.[video]'") from e
  if path.endswith(".png"):
    imageio.imwrite(path, frames[len(frames) // 2])
  elif path.endswith(".gif"):
    imageio.mimsave(path, frames, duration=1000.0 / fps)
  else:
    imageio.mimsave(path, frames, fps=fps, macro_block_size=8)


def build_parser() -> argparse.ArgumentParser:
  p = argparse.ArgumentParser(prog="python -m envdesign_jax.render",
                              description=__doc__.split("\n\n")[0])
  p.add_argument("run_dir", help="a run folder with policy/ (written by every train run)")
  p.add_argument("--seed", type=int, default=None, help="the trained seed (default: the first)")
  p.add_argument("--condition", default="0", help="condition index or label (default 0)")
  p.add_argument("--steps", type=int, default=None, help="agent steps (default: the time limit)")
  p.add_argument("--episode-seed", type=int, default=0, help="key of the reset (0)")
  p.add_argument("--width", type=int, default=480)
  p.add_argument("--height", type=int, default=360)
  p.add_argument("--side-by-side", action="store_true",
                 help="the PyBullet original beside the port, replaying the port's actions from "
                      "its initial state (needs the 'parity' extra)")
  p.add_argument("--closed-loop", action="store_true",
                 help="with --side-by-side: the policy drives the original from its own "
                      "observations instead of the replayed actions")
  p.add_argument("--out", required=True, help="FILE.mp4, FILE.gif or FILE.png (the middle frame)")
  return p


def main(argv=None) -> int:
  a = build_parser().parse_args(argv)
  cond = int(a.condition) if a.condition.isdigit() else a.condition
  try:
    frames, ep, info = render_policy(a.run_dir, a.seed, cond, a.steps, a.width, a.height,
                                     a.episode_seed)
    act = policy_lib.load_policy(a.run_dir, cond, a.seed)[0] if a.closed_loop else None
    if a.side_by_side:
      check_side_by_side(info)
      # the parity bridge imports pybullet (the optional 'parity' extra): only for this option
      from envdesign_jax.parity import video
      d = camera_distance(render_model(info["robot"]))
      frames = video.side_by_side(frames, video.bullet_frames(info["robot"], ep, a.width,
                                                               a.height, distance=d, act=act))
    write_video(a.out, frames, 1.0 / ep.control_dt)
  except ValueError as e:
    print(f"error: {e}", file=sys.stderr)
    return 2
  print(f"{a.out}: {len(frames)} frames of {info['robot']} seed {info['seed']} "
        f"[{info['conditions'][info['condition_index']]['label']}], return "
        f"{ep.rewards.sum():.1f} over {len(ep.actions)} steps ({info['env_steps']} env steps "
        "of training)")
  return 0


if __name__ == "__main__":
  sys.exit(main())
