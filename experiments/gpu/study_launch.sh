# Started by study.sh (with setsid): one study process per PLAN item (a robot and its sections),
# all at once on the one GPU, each stopping itself before MAX_MIN minutes; then every section's
# outputs rewritten over all the robots that ran it (--report-only), and $W/study.done.
S=$1; W=$(dirname $S)
ARGS="--seeds $SEEDS --budget $BUDGET --out $S --max-minutes $MAX_MIN --segment-evals $SEG --no-buffer-checkpoints $EXTRA"
for item in $PLAN; do
  robot=${item%%=*}; sections=${item#*=}
  $PY -m envdesign_jax.study $sections --robots $robot $ARGS > $W/logs/study_$robot.log 2>&1 &
done
wait
for sec in $(for item in $PLAN; do echo ${item#*=} | tr , '\n'; done | sort -u); do
  robots=$(for item in $PLAN; do case ",${item#*=}," in *",$sec,"*) echo ${item%%=*};; esac; done | paste -sd,)
  $PY -m envdesign_jax.study $sec --robots $robots $ARGS --report-only >> $W/logs/study_report.log 2>&1
done
date -u > $W/study.done
