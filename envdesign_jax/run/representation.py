"""Representation specs: ``RUN_DIR[:SEED][@STEP]`` names the trained actor of a run folder whose
frozen hidden layers become a new agent's input (td3.frozen_representation).

A run records the spec pinned down, ``ABS_RUN_DIR:SEED@STEP``, so that a resume or an
evaluation rebuilds the same representation. Two specs name the same actor (``same_actor``)
when they have the same ``actor_key`` (the source folder's name, the seed and the step) and,
where both checkpoints are there, the same checkpoint files, not only when their absolute paths
agree: a results tree moved or copied elsewhere (with or without its checkpoints) still holds
the same runs, and ``relocate`` finds the source folder again beside the run that recorded it.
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


def _has_step(src: str, step: int) -> bool:
  return os.path.isdir(os.path.join(src, "checkpoints", str(step)))


def relocate(spec: str, run_dir: str) -> str:
  """The pinned ``spec`` recorded by the run in ``run_dir``, its source folder found again when
  the tree was moved: of the folder of the same name beside ``run_dir`` and the recorded path,
  the first that holds checkpoint STEP, else the first that is a run folder; unchanged when
  neither is (or ``spec`` is not pinned: the caller's error names it)."""
  try:
    src, seed, step = split_resolved(spec)
  except ValueError:
    return spec
  here = os.path.join(os.path.dirname(os.path.abspath(run_dir)),
                      os.path.basename(os.path.normpath(src)))
  for ok in (lambda d: _has_step(d, step),
             lambda d: os.path.isfile(os.path.join(d, "config.json"))):
    for d in (here, src):
      if ok(d):
        return spec if os.path.normpath(d) == os.path.normpath(src) else f"{d}:{seed}@{step}"
  return spec


def _manifest(spec: str) -> bytes | None:
  src, _, step = split_resolved(spec)
  path = os.path.join(src, "checkpoints", str(step), "manifest.json")    # run.checkpoint's
  if not os.path.isfile(path):
    return None
  with open(path, "rb") as f:
    return f.read()


def same_actor(a: str | None, b: str | None) -> bool:
  """Whether two recorded specs name the same actor: the same text; else the same actor_key
  and, where both source checkpoints are there to compare, the same checkpoint (their
  manifests, the sha256 of every file); by the key alone where one was moved or copied
  without its checkpoints."""
  if a == b:
    return True
  key = actor_key(a)
  if key != actor_key(b) or not isinstance(key, tuple):
    return False
  ma, mb = _manifest(a), _manifest(b)
  return ma is None or mb is None or ma == mb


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
