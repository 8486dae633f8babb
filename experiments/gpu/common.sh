# Sourced by the device scripts below: the carried wheels, one compilation cache, no preallocation
# (several training processes share the one GPU).
source benchmarks/device_setup.sh
export JAX_COMPILATION_CACHE_DIR=/tmp/jaxcache JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS=0
export XLA_PYTHON_CLIENT_PREALLOCATE=false
export CB_FLAGS="--xla_gpu_enable_command_buffer=+CONDITIONAL,+WHILE"
W=/tmp/gpu; mkdir -p $W/logs $W/runs
