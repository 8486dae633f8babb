"""The ISD generalisation test as a user runs it on the CPU: the study command in a subprocess
without the tests' XLA flags (tests/conftest.py turns XLA's CPU fusion emitters off to halve
compile times, which also hid this). With the test values vmapped as a third axis of one
program, XLA's CPU backend (jaxlib 0.10.2) crashed with a segmentation fault while running the
generalisation program on Hopper (2026-12-17, before the fix in study/stages.cross_test). Slow:
about 6 minutes of compiling at XLA's default settings on two cores."""
from __future__ import annotations

import os
import subprocess
import sys

import pandas as pd
import pytest


@pytest.mark.slow
def test_isd_generalisation_runs_at_xla_default_settings(tmp_path):
  env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
  cmd = [sys.executable, "-X", "faulthandler", "-m", "envdesign_jax.study", "isd",
         "--robots", "hopper", "--seeds", "2", "--budget", "400", "--start-steps", "200",
         "--eval-every", "200", "--eval-episodes", "2", "--hidden", "16,16",
         "--segment-evals", "1", "--out", str(tmp_path)]
  res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=1800)
  assert res.returncode == 0, res.stderr[-3000:]
  gen = pd.read_csv(tmp_path / "isd" / "generalisation.csv")
  assert len(gen) == 8 * 8 * 2 and gen.test_return.notna().all()
