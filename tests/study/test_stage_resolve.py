"""The pre-trained condition's job is found again in a results folder that was moved or copied
without checkpoints: its finished run's recorded representation spec is used, not a fresh
pin to the baseline's checkpoint (which such a folder lacks, and whose absolute path moved)."""
from __future__ import annotations

import json
import os

from envdesign_jax.study.runner import _baseline_actor


def _folder(root, name, n_rows, representation=None):
  d = os.path.join(root, "runs", "hopper", name)
  os.makedirs(d)
  record = {"robot": "hopper", "td3": {"total_steps": 400, "eval_every": 200},
            "seeds": [0, 1], "conditions": [{}], "representation": representation}
  with open(os.path.join(d, "config.json"), "w") as f:
    json.dump(record, f)
  with open(os.path.join(d, "curves.csv"), "w") as f:
    f.write("env_steps,seed,test_return\n")
    f.write("".join(f"{200 * (i // 2)},{i % 2},1.0\n" for i in range(n_rows)))
  return d


def test_a_finished_pretrained_run_gives_its_recorded_spec(tmp_path):
  base = _folder(tmp_path, "default-aaaa", 6)           # 3 evaluations x 2 seeds: finished
  spec = "/somewhere/else/runs/hopper/default-aaaa:1@2"  # where it was trained
  _folder(tmp_path, "default+representation-bbbb", 6, spec)
  info = {"folder": "default-aaaa", "seed": 1, "path": base}
  assert _baseline_actor(str(tmp_path), "hopper", info) == (spec, "")


def test_no_recorded_run_and_no_checkpoint_waits_with_the_reason(tmp_path):
  base = _folder(tmp_path, "default-aaaa", 6)
  # an unfinished run, and a finished one trained on another seed, do not count
  _folder(tmp_path, "default+representation-bbbb", 4, "/x/runs/hopper/default-aaaa:1@2")
  _folder(tmp_path, "default+representation-cccc", 6, "/x/runs/hopper/default-aaaa:0@2")
  spec, why = _baseline_actor(str(tmp_path), "hopper",
                              {"folder": "default-aaaa", "seed": 1, "path": base})
  assert spec is None
  assert "cannot be read" in why and "has no checkpoint" in why and "default-aaaa" in why
