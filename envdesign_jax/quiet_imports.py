"""Imports mujoco.mjx without its notice about an optional backend this project does not use.

mujoco-mjx (3.17) ``print``s "Failed to import warp: No module named 'warp'" and "Failed to import
mujoco_warp: No module named 'warp'" to stdout on import when the optional ``warp-lang`` package
(its CUDA Warp backend, the ``mujoco-mjx[warp]`` extra) is absent (mujoco/mjx/warp/__init__.py).
envdesign_jax runs the JAX implementation of MJX only, so the absence is the expected state and
the two lines are noise on every ``import envdesign_jax`` and every ``--help``. They are dropped
here, exactly those lines and only for that cause; anything else printed during the import (warp
installed but broken, another message) is passed on unchanged. ``envdesign_jax/__init__.py``
imports this module first, before anything imports mujoco.mjx (brax does too).
"""
from __future__ import annotations

import contextlib
import io
import re
import sys

# the expected notices: the optional warp backend not installed
_ABSENT_WARP = re.compile(r"^Failed to import (warp|mujoco_warp): No module named 'warp'$")


def _passed_on(text: str) -> str:
  """``text`` without the expected notices."""
  return "".join(ln for ln in text.splitlines(keepends=True)
                 if not _ABSENT_WARP.match(ln.rstrip("\n")))


_captured = io.StringIO()
try:
  with contextlib.redirect_stdout(_captured):
    import mujoco.mjx  # noqa: F401  (imported for its side effect: the notices, captured)
finally:                     # also when the import fails: what it printed is not lost
  sys.stdout.write(_passed_on(_captured.getvalue()))
