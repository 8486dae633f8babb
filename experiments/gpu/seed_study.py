"""Seeds a new GPU work folder from the committed results (experiments/gpu/study.sh):
  python3 experiments/gpu/seed_study.py SRC DEST SEEDS BUDGET "PLAN"
copies SRC's sections whose findings.json was written for seeds 0..SEEDS-1 x BUDGET env steps
(a section of other settings would mix its rows and commands into this plan's report) and
SRC/runs/<robot>/ of every robot whose PLAN item names no section with a stage that needs the
trained baseline's policies (representation, or all): the committed runs keep no checkpoints,
so such a robot starts from nothing and its baseline trains again, as the stage's source. Back
in results/ beside the committed baseline, that copy stays the stage's source (its
stages.json entry) and every section reports the copy trained first (study.jobs.locate).
Into a work folder that holds a study already (study.sh with RESTART=1 and another PLAN), it
tops up: it copies only the sections and the run folders that DEST lacks (by name; DEST's own,
newer, are kept), so that the next PLAN's sections cover the robots of results/ again, not only
the robots the first PLAN seeded (2026-12-24: Ant's survival bonus, trained after a PLAN
that had left runs/hopper/ out, wrote a section of Ant alone).
Prints what it left out.
Standard library only (the device's python3 runs it before any set-up)."""
import json
import os
import shutil
import sys

STAGED = {"representation", "all"}     # sections whose stage 2 reads the baseline's checkpoints


def main(src: str, dest: str, seeds: str, budget: str, plan: str) -> None:
  want = (list(range(int(seeds))), int(budget))
  fresh = sorted({item.split("=", 1)[0] for item in plan.split()
                  if STAGED & set(item.split("=", 1)[-1].split(","))})
  os.makedirs(os.path.join(dest, "runs"), exist_ok=True)
  kept = []
  for name in sorted(os.listdir(src)):
    path = os.path.join(src, name, "findings.json")
    if not os.path.isfile(path) or os.path.exists(os.path.join(dest, name)):
      continue
    with open(path) as f:
      fj = json.load(f)
    if (fj["seeds"], fj["budget"]) != want:
      print(f"not seeded: {name}/ (seeds {fj['seeds']} x {fj['budget']} env steps; this plan "
            f"seeds {want[0]} x {want[1]})")
      continue
    shutil.copytree(os.path.join(src, name), os.path.join(dest, name))
    kept.append(f"{name}/")
  runs = os.path.join(src, "runs")
  for robot in sorted(os.listdir(runs)):
    if robot == "logs" or not os.path.isdir(os.path.join(runs, robot)):
      continue
    have = os.path.join(dest, "runs", robot)
    there = os.listdir(have) if os.path.isdir(have) else []     # this work folder's own
    if robot in fresh:
      print(f"not seeded: runs/{robot}/ (its PLAN item names a section whose stage needs the "
            "baseline's checkpoints, which results/ does not keep: it trains again)")
      if any(not os.path.isdir(os.path.join(have, d, "checkpoints")) for d in there):
        print(f"WARNING: runs/{robot}/ of this work folder holds folders seeded by an earlier "
              "PLAN, without checkpoints: a baseline among them counts as finished and the "
              "stages on its policies cannot train here (a fresh machine, or remove them)")
      continue
    new = [d for d in sorted(os.listdir(os.path.join(runs, robot))) if d not in there]
    for d in new:
      shutil.copytree(os.path.join(runs, robot, d), os.path.join(have, d))
    if new:
      kept.append(f"runs/{robot}/ ({len(new)} folder(s) beside {len(there)} of this work folder)"
                  if there else f"runs/{robot}/")
  print(f"seeded {dest} from {src}: {' '.join(kept) or 'nothing'}")


if __name__ == "__main__":
  if len(sys.argv) != 6:
    sys.exit(__doc__)
  main(*sys.argv[1:])
