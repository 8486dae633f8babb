# Started by study.sh (with setsid): ONE study process for the whole PLAN (its items "robot=
# section,section ..." as `python -m envdesign_jax.study "$PLAN"` takes them), within MAX_MIN
# minutes, so that each next program compiles while one trains from one robot to the next too
# (run.ahead; until 2026-12-22 one process ran per item, each compiling its first program in
# front of its training: 162 s for Walker2D's held program that lease). Its order: every item's
# first-stage programs in PLAN order, then the stage-2 ones (phase, pre-trained) in PLAN order,
# then the cross-tests (isd, torque_limits: about a minute a robot, after MAX_MIN) and every
# section's outputs over all the robots that ran it. A program that raises does not stop the
# others (the process then exits 1 after writing the sections); if the process fails anyway,
# the sections are rewritten one by one (--report-only) from what finished. Then study.done.
S=$1; W=$(dirname $S)
ARGS="--seeds $SEEDS --budget $BUDGET --out $S --segment-evals $SEG --no-buffer-checkpoints $EXTRA"
if ! $PY -m envdesign_jax.study "$PLAN" $ARGS --max-minutes $MAX_MIN >> $W/logs/study_plan.log 2>&1; then
  echo "the study process failed (above): writing each section from what finished" >> $W/logs/study_plan.log
  for sec in $(for item in $PLAN; do echo ${item#*=} | tr , '\n'; done | sort -u); do
    robots=$(for item in $PLAN; do case ",${item#*=}," in *",$sec,"*) echo ${item%%=*};; esac; done | paste -sd,)
    $PY -m envdesign_jax.study $sec --robots $robots $ARGS --max-minutes $MAX_MIN --report-only \
      >> $W/logs/study_report.log 2>&1
  done
fi
date -u > $W/study.done
