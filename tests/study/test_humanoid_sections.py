"""Humanoid's two sections (control_frequency, representation) end to end on the CPU at a tiny
budget, as a lease would run them (`PLAN="humanoid=control_frequency,representation"`): no GPU
run of Humanoid exists yet, so this is what checks its programs before one. Marked slow: three
Humanoid programs of about four minutes of compile each on two cores (659 s in all,
2026-12-24)."""
from __future__ import annotations

import json
import os

import pytest

from envdesign_jax.robots import asset_digest
from envdesign_jax.study import SECTIONS, run_sections
from tests.study.test_sections_run import SEEDS, _check_outputs, _settings


@pytest.mark.slow
def test_humanoid_s_sections_end_to_end(tmp_path):
  secs = [SECTIONS["control_frequency"], SECTIONS["representation"]]
  run_sections(secs, ["humanoid"], _settings(tmp_path), "cmd humanoid")
  cf, _ = _check_outputs(str(tmp_path), "control_frequency", 4, robot="humanoid")
  rep, _ = _check_outputs(str(tmp_path), "representation", 2, robot="humanoid")
  assert set(cf.condition) == {"AR=1", "AR=2", "AR=3", "AR=4"}
  assert set(rep.condition) == {"baseline", "joint positions"}
  # three programs: the baseline (both sections' reference, trained once), AR 2-4 held in one,
  # and joint positions (another observation: a static config of its own)
  folders = sorted(os.listdir(tmp_path / "runs" / "humanoid"))
  assert len(folders) == 3, folders
  ref = set(cf[cf.condition == "AR=1"].run_folder)
  assert ref == set(rep[rep.condition == "baseline"].run_folder) and len(ref) == 1
  assert cf[cf.condition != "AR=1"].run_folder.nunique() == 1
  (jp,) = set(rep[rep.condition == "joint positions"].run_folder)
  assert jp not in ref
  def config(folder):
    with open(tmp_path / folder / "config.json") as f:
      return json.dumps(json.load(f))
  assert '"joint_positions": true' in config(jp) and "joint_positions" not in config(*ref)
  # train_run records the physics the runs trained on (tests/run/test_asset_identity.py)
  assert {json.loads(config(f))["asset"] for f in (jp, *ref)} == {asset_digest("humanoid")}
  assert sorted(set(rep.seed)) == list(SEEDS)
