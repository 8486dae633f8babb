"""The check experiments/gpu/collect_study.sh makes before it unpacks an archive:
  python3 experiments/gpu/collect_check.py UNPACKED_STUDY DEST
exits with a message naming what would be lost (and unpacks nothing) where the archive would
replace a section of DEST by one of other seeds or budget, by one covering fewer robots, or by
none yet, or a run folder's curves by shorter ones. Standard library only."""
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


def main(new: str, dest: str) -> None:
  bad = []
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
  if bad:
    sys.exit("collect_study.sh: nothing unpacked, it would replace what is there:\n  "
             + "\n  ".join(bad) + "\nunpack into a folder of its own, e.g. "
             f"bash experiments/gpu/collect_study.sh TGZ {dest.rstrip('/')}_2")


if __name__ == "__main__":
  main(*sys.argv[1:3])
