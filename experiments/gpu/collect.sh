# Packs what the runs have written so far (no checkpoints) into $OUT/runs.tgz, and shows progress.
W=/tmp/gpu
for f in $W/logs/*.log; do echo "== $f"; tail -n 2 $f; done
cd $W && tar czf $OUT/runs.tgz --exclude=checkpoints runs logs best_flags 2>/dev/null; ls -la $OUT
