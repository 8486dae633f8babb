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
# by shorter ones. Unpack such an archive into a folder of its own (the second argument). It
# unpacks, with a WARNING naming them, run folders that another training replaces (the same
# name trained anew on the device: check `git diff` of the sections that reported them).
set -euo pipefail
tgz=$1; dest=${2:-results}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
tar xzf "$tgz" -C "$tmp"
python3 "$(dirname "$0")/collect_check.py" "$tmp/study" "$dest"
stamp=$(date -u -d "$(cat "$tmp/study.started" 2>/dev/null || date -u)" +%Y%m%dT%H%MZ)
mkdir -p "$dest/runs/logs/$stamp"
cp -r "$tmp/study/." "$dest/"
cp "$tmp"/logs/*.log "$dest/runs/logs/$stamp/" 2>/dev/null || true
find "$dest" -name .lock -delete
echo "unpacked into $dest (logs: $dest/runs/logs/$stamp):"; ls "$dest"
