"""The check experiments/gpu/collect_study.sh makes before it unpacks an archive:
  python3 experiments/gpu/collect_check.py UNPACKED_STUDY DEST
exits with a message naming what would be lost (and unpacks nothing) where the archive would
replace a section of DEST by one of other seeds or budget, by one covering fewer robots, or by
none yet, or a run folder's curves by shorter ones. A run folder that another training replaces
(same name, a run_info.json that started at another time: a baseline trained again on the device
as a stage's source, 2026-12-24) is unpacked, and named in a warning: the sections that reported
the earlier training now report this one. Standard library only."""
import csv
import json
import os
import sys


def robots(d):
  path = os.path.join(d, "curves.csv")
  if not os.path.isfile(path):
    return set()
  with open(path) as f:
    return {row["robot"] for row in csv.DictReader(f)}


def rows(path):
  if not os.path.isfile(path):
    return 0
  with open(path) as f:
    return sum(1 for _ in csv.DictReader(f))


def started(run_dir):
  """When the folder's training first started (run_info.json's first record), or None."""
  try:
    with open(os.path.join(run_dir, "run_info.json")) as f:
      records = json.load(f)
    return records[0].get("started_utc") if isinstance(records, list) and records else None
  except (OSError, ValueError, AttributeError):
    return None


def main(new: str, dest: str) -> None:
  bad, replaced = [], []
  for name in sorted(os.listdir(new)):
    if name == "runs" or not os.path.isdir(os.path.join(new, name)):
      continue
    a, b = (os.path.join(r, name, "findings.json") for r in (new, dest))
    if os.path.isfile(b) and not os.path.isfile(a):    # packed before the section was written
      bad.append(f"{name}: {dest}/{name} has a report, the archive's has none yet")
    if not (os.path.isfile(a) and os.path.isfile(b)):
      continue
    with open(a) as f, open(b) as g:
      fa, fb = json.load(f), json.load(g)
    if (fa["budget"], fa["seeds"]) != (fb["budget"], fb["seeds"]):
      bad.append(f"{name}: {dest}/{name} is seeds {fb['seeds']} x {fb['budget']} env steps, "
                 f"the archive's seeds {fa['seeds']} x {fa['budget']}")
    lost = robots(os.path.dirname(b)) - robots(os.path.dirname(a))
    if lost:
      bad.append(f"{name}: {dest}/{name} covers {', '.join(sorted(lost))}, the archive's does not")
  runs = os.path.join(new, "runs")
  for robot in sorted(os.listdir(runs)) if os.path.isdir(runs) else []:
    for folder in sorted(os.listdir(os.path.join(runs, robot))):
      there = rows(os.path.join(dest, "runs", robot, folder, "curves.csv"))
      here = rows(os.path.join(runs, robot, folder, "curves.csv"))
      if here < there:      # e.g. a cut-off run started again from zero and cut off earlier
        bad.append(f"runs/{robot}/{folder}: {dest} has {there} curve rows, the archive {here}")
      was, now = (started(os.path.join(r, robot, folder))
                  for r in (os.path.join(dest, "runs"), runs))
      if was and now and was != now:
        replaced.append(f"runs/{robot}/{folder}: trained {was} in {dest}, {now} in the archive")
  if bad:
    sys.exit("collect_study.sh: nothing unpacked, it would replace what is there:\n  "
             + "\n  ".join(bad) + "\nunpack into a folder of its own, e.g. "
             f"bash experiments/gpu/collect_study.sh TGZ {dest.rstrip('/')}_2")
  if replaced:
    print("collect_study.sh: WARNING, another training replaces these run folders (the "
          "sections that reported the earlier one now report this one; `git diff` shows it, "
          "and the earlier copy stays in git):\n  " + "\n  ".join(replaced))


if __name__ == "__main__":
  main(*sys.argv[1:3])
