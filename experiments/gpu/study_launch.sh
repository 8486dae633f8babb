# Started by study.sh (with setsid): one study process per PLAN item (a robot and its sections),
# ONE AFTER THE OTHER on the one GPU (three training processes at once on an H100 gave half the
# throughput of one alone: results/gpu_learning_short/README.md), all of them within MAX_MIN
# minutes from the start (each process is given what is left, and stops itself at a segment
# boundary before it); then every section's outputs rewritten over all the robots that ran it
# (--report-only), and $W/study.done.
S=$1; W=$(dirname $S)
ARGS="--seeds $SEEDS --budget $BUDGET --out $S --segment-evals $SEG --no-buffer-checkpoints $EXTRA"
t0=$(date +%s)
for item in $PLAN; do
  robot=${item%%=*}; sections=${item#*=}
  left=$(( MAX_MIN - ($(date +%s) - t0) / 60 ))
  if [ $left -lt 2 ]; then echo "no time left for $item" >> $W/logs/study_$robot.log; continue; fi
  $PY -m envdesign_jax.study $sections --robots $robot $ARGS --max-minutes $left \
    >> $W/logs/study_$robot.log 2>&1
done
for sec in $(for item in $PLAN; do echo ${item#*=} | tr , '\n'; done | sort -u); do
  robots=$(for item in $PLAN; do case ",${item#*=}," in *",$sec,"*) echo ${item%%=*};; esac; done | paste -sd,)
  $PY -m envdesign_jax.study $sec --robots $robots $ARGS --max-minutes $MAX_MIN --report-only \
    >> $W/logs/study_report.log 2>&1
done
date -u > $W/study.done
