# Sourced by the device scripts: the carried wheels (benchmarks/device_setup.sh), one persistent
# compilation cache, no preallocation (several training processes share the one GPU), the work
# folder $W (runs, logs) that outlives a command while the machine stays warm.
source benchmarks/device_setup.sh
export JAX_COMPILATION_CACHE_DIR=/tmp/jaxcache JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS=0
export XLA_PYTHON_CLIENT_PREALLOCATE=false
W=/tmp/gpu; mkdir -p $W/logs $W/runs
