# One device call that starts everything: the learning and factor runs (launch.sh, started with
# setsid so that they outlive this command, with while loops and conditionals in XLA's command
# buffers) at once, then, beside them, the flag comparison for Hopper x 10 seeds (flag_test.sh;
# its timings are taken while the runs share the GPU and the CPUs: a comparison, not a table),
# then waits for the runs up to $1 seconds in all and packs what they wrote.
source experiments/gpu/common.sh
t0=$(date +%s)
echo "$CB_FLAGS" > $W/best_flags
(setsid nohup bash experiments/gpu/launch.sh > $W/logs/launch.log 2>&1 < /dev/null &)
FLAG_SEEDS=10 bash experiments/gpu/flag_test.sh > $W/logs/flag_test.log 2>&1
cp $W/logs/flag_test.log $OUT/ 2>/dev/null
left=$(( ${1:-500} - $(date +%s) + t0 ))
bash experiments/gpu/poll.sh $(( left > 10 ? left : 10 ))
