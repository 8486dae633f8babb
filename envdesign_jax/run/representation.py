"""Representation specs: ``RUN_DIR[:SEED][@STEP]`` names the trained actor of a run folder whose
frozen hidden layers become a new agent's input (td3.frozen_representation).

A run records the spec pinned down, ``ABS_RUN_DIR:SEED@STEP``, so that a resume or an
evaluation rebuilds the same representation. The actor is identified by ``actor_key`` (the
source folder's name, the seed and the step), not by the absolute path: a results tree moved or
copied elsewhere still holds the same runs, and ``relocate`` finds the source folder again
beside the run that recorded it. (The study's folder names hash their run's config; two
hand-named folders of one name in different trees count as the same source.)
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


def actor_key(spec: str | None):
  """What identifies the actor a recorded spec names wherever the folders lie: (the source run
  folder's name, seed, step) of a pinned spec; None for None; any other text as it is."""
  if not spec:
    return None
  try:
    run_dir, seed, step = split_resolved(spec)
  except ValueError:
    return spec
  return os.path.basename(os.path.normpath(run_dir)), seed, step


def relocate(spec: str, run_dir: str) -> str:
  """The pinned ``spec`` recorded by the run in ``run_dir``, with its source folder found again
  when the tree was moved: the recorded path while it is a run folder, else the folder of the
  same name beside ``run_dir``; unchanged when neither exists (the caller's error names it)."""
  src, seed, step = split_resolved(spec)
  if os.path.isfile(os.path.join(src, "config.json")):
    return spec
  here = os.path.join(os.path.dirname(os.path.abspath(run_dir)), os.path.basename(src))
  if os.path.isfile(os.path.join(here, "config.json")):
    return f"{here}:{seed}@{step}"
  return spec


def check_pinned(spec: str) -> None:
  """A clear error unless the source run of the pinned ``spec`` has its checkpoint STEP."""
  src, _, step = split_resolved(spec)
  steps = []
  if os.path.isdir(os.path.join(src, "checkpoints")):     # the manager would make the folder
    mngr = manager(src)
    try:
      steps = sorted(mngr.all_steps())
    finally:
      mngr.close()
  if step not in steps:
    raise ValueError(f"representation {spec!r}: {src!r} has no checkpoint {step} "
                     f"(it has {steps or 'none'})")
