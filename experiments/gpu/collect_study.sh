#!/usr/bin/env bash
# Unpacks what a device call of experiments/gpu/study.sh brought back (its study.tgz) into the
# results folder (default results/): the section folders (<section>/: curves, figure, table,
# findings, README), STUDY.md, and runs/<robot>/<folder>/ (curves, episodes, config, timing,
# run_info; no checkpoints, no policy exports), the device's logs under runs/logs/<the study's
# last (re)start, UTC>/ (a RESTART=1 call's logs hold the earlier calls' too). The folders keep
# the names the study gave them, so `python -m envdesign_jax.study SECTION --out results ...`
# with the same seeds and budget finds these runs finished and trains only what is missing.
#   bash experiments/gpu/collect_study.sh /work/.device/.../study.tgz [results]
# It unpacks nothing (and says why) where that would replace a section of the results folder by
# one of other seeds or another budget, by one that covers fewer robots (study.sh starts the
# device from results/ so that its sections cover the robots run before; SEED_FROM= turns that
# off), or by none (an archive packed before the section was written), or a run folder's curves
# by shorter ones. Unpack such an archive into a folder of its own (the second argument).
set -euo pipefail
tgz=$1; dest=${2:-results}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
tar xzf "$tgz" -C "$tmp"
python3 - "$tmp/study" "$dest" <<'PY'
import csv, json, os, sys
new, dest = sys.argv[1:]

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
PY
stamp=$(date -u -d "$(cat "$tmp/study.started" 2>/dev/null || date -u)" +%Y%m%dT%H%MZ)
mkdir -p "$dest/runs/logs/$stamp"
cp -r "$tmp/study/." "$dest/"
cp "$tmp"/logs/*.log "$dest/runs/logs/$stamp/" 2>/dev/null || true
find "$dest" -name .lock -delete
echo "unpacked into $dest (logs: $dest/runs/logs/$stamp):"; ls "$dest"
