"""A sweep split over several devices (jax.sharding / shard_map) gives every seed the result it
gets on one device. Needs several devices, so it runs in a child process on 4 virtual CPU
devices (XLA_FLAGS=--xla_force_host_platform_device_count=4)."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_results_do_not_depend_on_the_number_of_devices(tmp_path):
  env = dict(os.environ)
  env["XLA_FLAGS"] = (env.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=4")
  env["JAX_PLATFORMS"] = "cpu"
  p = subprocess.run([sys.executable, "-m", "tests.helpers.sharded_sweep", str(tmp_path)],
                     env=env, cwd=ROOT, capture_output=True, text=True, timeout=1200)
  assert p.returncode == 0, p.stderr[-3000:]
  line = [ln for ln in p.stdout.splitlines() if ln.startswith("RESULT ")][-1]
  r = json.loads(line[len("RESULT "):])
  assert r["n_devices_visible"] == 4
  one = r["1"]
  for n in ("2", "4"):
    np.testing.assert_allclose(r[n]["test_return"], one["test_return"], rtol=1e-5, atol=1e-4,
                               err_msg=f"{n} devices")
    np.testing.assert_allclose(r[n]["critic_loss"], one["critic_loss"], rtol=1e-4, atol=1e-5)
    # the returned state holds the 3 real seeds only (padding dropped), from n devices
    assert r[n]["state_shape"][:2] == [2, 3], r[n]["state_shape"]
  assert r["4"]["state_devices"] == 4 and r["1"]["state_devices"] == 1
  assert "on 4 device(s)" in r["4"]["log"] and "1 padding seed" in r["4"]["log"], r["4"]["log"]
  assert "on 2 device(s)" in r["2"]["log"] and "padding" in r["2"]["log"]
  for n in ("2", "1"):
    res = r[f"resumed_on_{n}"]
    assert "resumed from" in res["log"] and res["periods_this_call"] == 2, res
    np.testing.assert_allclose(res["test_return"], r["4"]["test_return"], rtol=1e-5, atol=1e-4)
  # the seeds differ from each other (the comparison is not between constant curves)
  assert len(set(np.round(one["test_return"], 3))) > 3
