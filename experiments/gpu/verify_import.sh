# A check that fits the remainder of a budget too small for a study: the carried wheels install,
# envdesign_jax imports on the GPU image (device_setup.sh prints MUJOCO_GL; 2026-12-17: it
# crashed there) and batched Hopper steps run (benchmarks/env_throughput.py, batch 16, into $OUT).
source benchmarks/device_setup.sh
python3 -m benchmarks.env_throughput --robots hopper --batches 16 --steps 10 --repeats 1 \
  --bullet-steps 0 --out $OUT/verify.md
