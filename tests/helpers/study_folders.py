"""Study run folders as train_run leaves them, written by hand for the stage tests (no training):
config.json, curves.csv and checkpoint manifests, at a tiny budget."""
from __future__ import annotations

import json
import os

from envdesign_jax.study import Settings
from envdesign_jax.td3 import TD3Config

TINY = TD3Config(total_steps=400, start_steps=200, eval_every=200)
SEEDS = (0, 1)


def run_folder(root, name, n_evals, record=None, returns=None, conditions=("default",)):
  """A run folder as train_run leaves it, without checkpoints: config.json and curves.csv with
  ``n_evals`` evaluations of each seed (3 = finished at 400 steps, eval every 200) of each of
  ``conditions`` (labels: "default" or one traced factor, "infinite_bootstrap=1.0"), the test
  return of evaluation i ``returns(condition, seed, i)`` (1.0 without). Written once, before
  any read."""
  d = os.path.join(root, "runs", "hopper", name)
  os.makedirs(d)
  record = record or {"robot": "hopper", "td3": TINY.to_dict(), "seeds": list(SEEDS),
                      "env_kwargs": {}, "eval_kwargs": {}, "curriculum": {},
                      "representation": None}
  traced = [{} if c == "default" else {c.split("=")[0]: float(c.split("=")[1])}
            for c in conditions]
  with open(os.path.join(d, "config.json"), "w") as f:
    json.dump({**record, "conditions": traced}, f)
  value = returns or (lambda c, seed, i: 1.0)
  with open(os.path.join(d, "curves.csv"), "w") as f:
    f.write("env_steps,seed,condition,test_return\n")
    f.write("".join(f"{200 * i},{seed},{c},{value(c, seed, i)}\n" for i in range(n_evals)
                    for c in conditions for seed in SEEDS))
  return d


def settings(out) -> Settings:
  return Settings(TINY, SEEDS, str(out), log=None)


def checkpoint(run_dir, step, manifest):
  """A checkpoint of ``step`` in ``run_dir``: its manifest alone (what same_actor compares)."""
  d = os.path.join(run_dir, "checkpoints", str(step))
  os.makedirs(d)
  with open(os.path.join(d, "manifest.json"), "w") as f:
    f.write(manifest)

