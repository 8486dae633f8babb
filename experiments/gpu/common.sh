# Sourced by the device scripts below: the carried wheels, one compilation cache, no preallocation
# (several training processes share the one GPU).
source benchmarks/device_setup.sh
export JAX_COMPILATION_CACHE_DIR=/tmp/jaxcache JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS=0
export XLA_PYTHON_CLIENT_PREALLOCATE=false
export CB_FLAGS="--xla_gpu_enable_command_buffer=+CONDITIONAL,+WHILE"
W=/tmp/gpu; mkdir -p $W/logs $W/runs

# One short Hopper run per environment-design factor (issue 5): "name|options".
FACTORS=(
  "f_traced|--no-checkpoint-buffer --condition kappa=0 --condition kappa=0.5 --condition survival_bonus=5,eval_survival_bonus=0 --condition torque_scale=0.75 --condition infinite_bootstrap=true"
  "f_no_contacts|--no-checkpoint --no-contacts"
  "f_joint_positions|--no-checkpoint --joint-positions"
  "f_phase|--no-checkpoint --phase --phase-period 0.6"
  "f_action_repeat|--no-checkpoint --action-repeat 2"
  "f_pd|--no-checkpoint --control pd --expl-noise 0.2"
  "f_curriculum|--no-checkpoint --curriculum kappa=step:0.3:0:10000 --curriculum torque_scale=linear:1.5:1:2000:16000"
)
# factor_runs CMD EXTRA SUFFIX: every factor run of CMD (the train command with its size) at
# once, EXTRA added (--max-periods 0: compile only), logs $W/logs/<name>SUFFIX.log.
factor_runs() {
  for f in "${FACTORS[@]}"; do
    $1 $2 ${f#*|} --run-dir $W/runs/${f%%|*} > $W/logs/${f%%|*}$3.log 2>&1 &
  done
}
# representation_run CMD: the pre-trained representation factor, from f_traced's trained actor.
representation_run() {
  $1 --no-checkpoint --representation $W/runs/f_traced:0 --run-dir $W/runs/f_representation \
    > $W/logs/f_representation.log 2>&1
}
