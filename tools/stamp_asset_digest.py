"""Stamps the "asset" of run folders written before config.json recorded it (run.folder).

A folder's physics is the assets/<robot>.xml of the commit its run_info.json names for every
call of the run (git.given where a device's copy of a tree recorded one, $ENVDESIGN_COMMIT: the
tree it ran; else git.commit): this reads that file from git (``git show
COMMIT:assets/<robot>.xml``), takes its robots.mjcf_digest and writes it into config.json as
"asset". A folder is left as it is, and listed, when it already has one, has no run_info.json,
its calls ran on different digests, a commit is not in this repository, or a call ran on a
dirty checkout whose changes touch assets/ or are too many to be listed (the file at the commit
may not be what ran).

    python -m tools.stamp_asset_digest results            # stamps, prints what it did
    python -m tools.stamp_asset_digest results --check    # stamps nothing; exit 1 if any would
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import subprocess
import sys

from envdesign_jax.robots import mjcf_digest
from envdesign_jax.run import run_info

# the repository whose history is read: the one this file is part of
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _digest_at(repo: str, commit: str, robot: str, cache: dict) -> str | None:
  if (commit, robot) not in cache:
    try:
      text = subprocess.run(["git", "-C", repo, "show", f"{commit}:assets/{robot}.xml"],
                            check=True, capture_output=True, text=True).stdout
      cache[commit, robot] = mjcf_digest(text)
    except (OSError, subprocess.CalledProcessError, ValueError):   # no such file, or no XML
      cache[commit, robot] = None
  return cache[commit, robot]


def folder_digest(path: str, robot: str, cache: dict, repo: str = REPO) -> tuple[str | None, str]:
  """(the digest of the asset ``path``'s run was trained on, or None; why not, if None)."""
  calls = run_info.read(path)
  if not calls:
    return None, "no run_info.json"
  gits = [c.get("git") or {} for c in calls]
  commits = [g.get("given") or g.get("commit") for g in gits]
  if not gits or not all(commits):
    return None, "a call without a commit"
  for g in gits:
    changes = g.get("changes") or []
    if g.get("given") or not g.get("dirty"):
      continue          # a device's tree is its given commit; its HEAD's changes are not it
    if len(changes) >= run_info.MAX_CHANGES or any(ch.startswith("assets/") for ch in changes):
      return None, "a call on a checkout with uncommitted changes to assets/ (or too many listed)"
  digests = {_digest_at(repo, c, robot, cache) for c in commits}
  if None in digests:
    return None, f"no readable assets/{robot}.xml at a commit it names, in {repo}"
  if len(digests) > 1:
    return None, f"its calls ran on different assets ({', '.join(sorted(digests))})"
  return digests.pop(), ""


def main(argv=None) -> int:
  ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  ap.add_argument("root", help="folder searched for run folders (config.json + run_info.json)")
  ap.add_argument("--check", action="store_true", help="write nothing; exit 1 if any would be")
  ap.add_argument("--repo", default=REPO, help="the git repository whose history holds the "
                  "assets (default: the one this tool is in)")
  args = ap.parse_args(argv)
  if not os.path.isdir(args.root):
    raise SystemExit(f"{args.root!r} is not a folder")
  cache, todo = {}, 0
  for cfg in sorted(glob.glob(os.path.join(args.root, "**", "config.json"), recursive=True)):
    path = os.path.dirname(cfg)
    with open(cfg) as f:
      record = json.load(f)
    if not isinstance(record, dict) or "robot" not in record or record.get("asset"):
      continue
    digest, why = folder_digest(path, record["robot"], cache, args.repo)
    if digest is None:
      print(f"left as it is: {path} ({why})")
      continue
    todo += 1
    print(f"{'would stamp' if args.check else 'stamped'} {path}: asset {digest}")
    if not args.check:
      record = {"robot": record["robot"], "asset": digest, **record}   # as train_run orders it
      with open(cfg, "w") as f:
        json.dump(record, f, indent=2)
  return 1 if args.check and todo else 0


if __name__ == "__main__":
  sys.exit(main())
