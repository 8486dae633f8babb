# Waits up to $1 seconds for launch.sh to finish (polling), then runs collect.sh.
for i in $(seq 1 $(( ${1:-500} / 10 ))); do [ -f /tmp/gpu/done ] && break; sleep 10; done
nvidia-smi --query-gpu=utilization.gpu,memory.used --format=csv,noheader
bash experiments/gpu/collect.sh
