"""Representation specs: ``RUN_DIR[:SEED][@STEP]`` names the trained actor of a run folder whose
frozen hidden layers become a new agent's input (td3.frozen_representation).

A run records the spec pinned down, ``ABS_RUN_DIR:SEED@STEP``, so that a resume or an
evaluation rebuilds the same representation.
"""
from __future__ import annotations

import json
import os

from envdesign_jax.run.checkpoint import manager


def resolve_representation(spec: str) -> str:
  """``RUN_DIR[:SEED][@STEP]`` pinned down as ``ABS_RUN_DIR:SEED@STEP`` (the seed defaults to
  the run's first, the step to its latest checkpoint)."""
  body, at, step = spec.rpartition("@") if "@" in spec else (spec, "", "")
  run_dir, seed = body, ""
  head, sep, tail = body.rpartition(":")
  if sep and tail.isdigit():
    run_dir, seed = head, tail
  if not os.path.isfile(os.path.join(run_dir, "config.json")):
    raise ValueError(f"representation {spec!r}: {run_dir!r} is not a run folder (no "
                     "config.json); give RUN_DIR, RUN_DIR:SEED or RUN_DIR:SEED@STEP of a "
                     "trained run")
  with open(os.path.join(run_dir, "config.json")) as f:
    seeds = list(json.load(f)["seeds"])
  s = int(seed) if seed else seeds[0]
  if s not in seeds:
    raise ValueError(f"representation {spec!r}: seed {s} is not in that run's seeds {seeds}")
  if at:
    if not step.isdigit():
      raise ValueError(f"representation {spec!r}: STEP after '@' must be a checkpoint number")
    n = int(step)
  else:
    mngr = manager(run_dir)
    n = mngr.latest_step()
    mngr.close()
    if n is None:
      raise ValueError(f"representation {spec!r}: {run_dir!r} has no checkpoint")
  return f"{os.path.abspath(run_dir)}:{s}@{n}"


def split_resolved(canonical: str) -> tuple[str, int, int]:
  """(run_dir, seed, step) of resolve_representation's ``ABS_RUN_DIR:SEED@STEP``."""
  body, _, step = canonical.rpartition("@")
  run_dir, _, seed = body.rpartition(":")
  return run_dir, int(seed), int(step)
