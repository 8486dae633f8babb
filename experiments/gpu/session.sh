# One device call that starts the learning runs (launch.sh, with setsid so that they outlive this
# command), then waits for them up to $1 seconds in all and packs what they wrote into $OUT. Call
# `bash experiments/gpu/poll.sh 540` again within 30 s of each return to keep the machine and
# collect; the runs stop themselves before MAX_MIN minutes.
source experiments/gpu/common.sh
t0=$(date +%s)
(setsid nohup bash experiments/gpu/launch.sh > $W/logs/launch.log 2>&1 < /dev/null &)
left=$(( ${1:-540} - $(date +%s) + t0 ))
bash experiments/gpu/poll.sh $(( left > 10 ? left : 10 ))
