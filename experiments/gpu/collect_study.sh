#!/usr/bin/env bash
# Unpacks what a device call of experiments/gpu/study.sh brought back (its study.tgz) into the
# results folder (default results/): the section folders (<section>/: curves, figure, table,
# findings, README), STUDY.md, and runs/<robot>/<folder>/ (curves, episodes, config, timing,
# run_info; no checkpoints, no policy exports), the device's logs under runs/logs/. The
# folders keep the names the study gave them, so `python -m envdesign_jax.study SECTION
# --out results ...` with the same seeds and budget finds these runs finished and trains only
# what is missing.
#   bash experiments/gpu/collect_study.sh /work/.device/.../study.tgz [results]
set -euo pipefail
tgz=$1; dest=${2:-results}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
tar xzf "$tgz" -C "$tmp"
mkdir -p "$dest/runs/logs"
cp -r "$tmp/study/." "$dest/"
cp "$tmp"/logs/*.log "$dest/runs/logs/" 2>/dev/null || true
find "$dest" -name .lock -delete
echo "unpacked into $dest:"; ls "$dest"
