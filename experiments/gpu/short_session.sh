# One device call of under 10 minutes, for a short lease: (1) compiles, in parallel processes
# into one persistent cache, the throughput programs (Hopper 1/10/100 seeds with XLA's default
# command buffers and with while loops and conditionals in them; the other robots at 10 seeds)
# and one short training run per environment-design factor; (2) times the throughput programs
# one at a time, alone on the GPU; (3) runs the factor runs together (cache hits); (4) packs all.
source experiments/gpu/common.sh
TT="python3 -m benchmarks.train_throughput --steps 300 --jax-cache /tmp/jaxcache"
F="python3 -m envdesign_jax.train --small --robot hopper --seeds 2 --no-resume"
t0=$(date +%s); stamp() { echo "[$(( $(date +%s) - t0 )) s] $*" | tee -a $OUT/session.log; }
stamp compile
for v in default cb; do
  f=""; [ $v = cb ] && f="$CB_FLAGS"
  for n in 1 10 100; do XLA_FLAGS="$f" $TT --robots hopper --seeds $n --repeats 1 > $W/logs/warm_${v}_$n.log 2>&1 & done
  [ $v = cb ] && for r in walker2d halfcheetah ant humanoid; do XLA_FLAGS="$f" $TT --robots $r --seeds 10 --repeats 1 > $W/logs/warm_${v}_$r.log 2>&1 & done
done
XLA_FLAGS="$CB_FLAGS" factor_runs "$F" "--max-periods 0" _warm
wait
stamp time
for v in default cb; do
  f=""; [ $v = cb ] && f="$CB_FLAGS"
  XLA_FLAGS="$f" $TT --robots hopper --seeds 10,1,100 --repeats 3 --json $OUT/tt_hopper_$v.json >> $OUT/session.log 2>&1
  stamp "hopper $v"
done
XLA_FLAGS="$CB_FLAGS" $TT --robots walker2d,halfcheetah,ant,humanoid --seeds 10 --repeats 3 --json $OUT/tt_others_cb.json >> $OUT/session.log 2>&1
stamp "others cb"
stamp factors
XLA_FLAGS="$CB_FLAGS" factor_runs "$F" "" ""
wait
XLA_FLAGS="$CB_FLAGS" representation_run "$F"
stamp done
bash experiments/gpu/collect.sh > /dev/null 2>&1
