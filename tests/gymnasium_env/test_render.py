"""render_mode="rgb_array": frames of the port's MjModel through mujoco.Renderer, in a fresh
interpreter each (mujoco picks its OpenGL backend from MUJOCO_GL when first imported)."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytest.importorskip("gymnasium")

ROOT = Path(__file__).resolve().parents[2]

RENDER = textwrap.dedent("""
    import mujoco, numpy as np
    try:
      mujoco.Renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), 8, 8).close()
    except Exception as err:
      print("NO_GL", type(err).__name__, err); raise SystemExit(0)
    import gymnasium
    from gymnasium.utils.env_checker import check_env
    import envdesign_jax.gymnasium_env as G
    env = gymnasium.make(G.GYM_IDS["hopper"], render_mode="rgb_array", width=96, height=64)
    check_env(env.unwrapped)                    # the render checks included
    env.reset(seed=0)
    first = env.render()
    for _ in range(15):
      env.step(np.full(3, 0.8, np.float32))
    later = env.render()
    assert first.shape == later.shape == (64, 96, 3) and first.dtype == np.uint8, first.shape
    assert first.std() > 1.0                    # a scene, not a blank frame
    assert not np.array_equal(first, later)     # the frame follows the state
    env.close(); env.close()
    print("RENDERED", env.unwrapped.metadata["render_fps"])
""")

NO_GL = textwrap.dedent("""
    import numpy as np, gymnasium
    import envdesign_jax.gymnasium_env as G
    env = gymnasium.make(G.GYM_IDS["hopper"], render_mode="rgb_array")
    env.reset(seed=0)                           # everything but render works without OpenGL
    try:
      env.render()
    except RuntimeError as err:
      print("ERROR", err)
""")


def _run(script, gl):
  env = {**os.environ, "MUJOCO_GL": gl, "PYTHONPATH": str(ROOT)}
  out = subprocess.run([sys.executable, "-c", script], cwd=ROOT, env=env, capture_output=True,
                       text=True, timeout=600)
  assert out.returncode == 0, out.stderr[-3000:]
  return out.stdout


def test_rgb_array_frames_on_egl():
  out = _run(RENDER, "egl")
  if out.startswith("NO_GL"):
    pytest.skip(f"no EGL context on this machine: {out.strip()}")
  # 1 / (4 substeps x 0.004125 s) = 60.6 agent steps per second
  assert "RENDERED 61" in out, out


def test_render_without_opengl_raises_a_clear_error():
  out = _run(NO_GL, "disable")
  assert "ERROR render_mode='rgb_array' needs an OpenGL context" in out, out
  assert "MUJOCO_GL=egl" in out
