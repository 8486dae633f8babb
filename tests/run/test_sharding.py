"""A sweep split over several devices (jax.sharding / shard_map) gives every seed the result it
gets on one device. Needs several devices, so it runs in a child process on 4 virtual CPU
devices (XLA_FLAGS=--xla_force_host_platform_device_count=4)."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _run_on_devices(module: str, n_devices: int, tmp_path, timeout: int) -> dict:
  """Runs ``python -m module tmp_path`` on ``n_devices`` virtual CPU devices (a fresh process:
  the device count is fixed when JAX starts) and returns the JSON of its last RESULT line."""
  env = dict(os.environ)
  env["XLA_FLAGS"] = (env.get("XLA_FLAGS", "")
                      + f" --xla_force_host_platform_device_count={n_devices}")
  env["JAX_PLATFORMS"] = "cpu"
  p = subprocess.run([sys.executable, "-m", module, str(tmp_path)], env=env, cwd=ROOT,
                     capture_output=True, text=True, timeout=timeout)
  assert p.returncode == 0, p.stderr[-3000:]
  line = [ln for ln in p.stdout.splitlines() if ln.startswith("RESULT ")][-1]
  return json.loads(line[len("RESULT "):])


def test_results_do_not_depend_on_the_number_of_devices(tmp_path):
  r = _run_on_devices("tests.helpers.sharded_sweep", 4, tmp_path, timeout=1200)
  assert r["n_devices_visible"] == 4
  one = r["1"]
  for n in ("2", "4"):
    np.testing.assert_allclose(r[n]["test_return"], one["test_return"], rtol=1e-5, atol=1e-4,
                               err_msg=f"{n} devices")
    np.testing.assert_allclose(r[n]["critic_loss"], one["critic_loss"], rtol=1e-4, atol=1e-5)
    # the returned state holds the 3 real seeds only (padding dropped), from n devices
    assert r[n]["state_shape"][:2] == [2, 3], r[n]["state_shape"]
  assert r["4"]["state_devices"] == 4 and r["1"]["state_devices"] == 1
  assert "on 4 device(s)" in r["4"]["log"] and "5 padding seed" in r["4"]["log"], r["4"]["log"]
  assert "on 2 device(s)" in r["2"]["log"] and "padding" in r["2"]["log"]
  for n in ("2", "1"):
    res = r[f"resumed_on_{n}"]
    assert "resumed from" in res["log"] and res["periods_this_call"] == 2, res
    np.testing.assert_allclose(res["test_return"], r["4"]["test_return"], rtol=1e-5, atol=1e-4)
  # the seeds differ from each other (the comparison is not between constant curves)
  assert len(set(np.round(one["test_return"], 3))) > 3


@pytest.mark.slow
def test_a_real_robot_on_two_devices_and_a_lone_seed_match_the_batch(tmp_path):
  """Hopper (MJX data holds zero-size arrays) trains sharded over 2 virtual CPU devices, resumes
  there, and every seed's curve equals its curve in a 1-device batch; a lone seed (run beside a
  padding seed) equals its curve in the batch of 2 exactly (issue 12). 2 vs 1 devices: float32
  round-off (the sharded program compiles apart; seen 2e-5 relative by the third evaluation).
  Marked slow: four Hopper TD3 compiles in a child process, the longest test of the suite (951 s
  of a 2 h CI sim on a slow 2-core machine); the toy sweep above covers sharding, padding and
  resume in CI."""
  r = _run_on_devices("tests.helpers.sharded_robot", 2, tmp_path, timeout=1800)
  assert r["n_devices_visible"] == 2
  assert r["lone_1dev"]["1"] == r["pair_1dev"]["1"]              # bit for bit
  assert "1 padding seed" in r["lone_1dev"]["log"]
  for seed in ("0", "1"):
    np.testing.assert_allclose(r["pair_2dev"][seed]["test_return"],
                               r["pair_1dev"][seed]["test_return"], rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(r["pair_2dev"][seed]["critic_loss"],
                               r["pair_1dev"][seed]["critic_loss"], rtol=1e-4, atol=1e-5)
  assert "on 2 device(s)" in r["pair_2dev"]["log"] and "resumed from" in r["pair_2dev"]["log"]
  assert len(r["pair_2dev"]["0"]["test_return"]) == 3
