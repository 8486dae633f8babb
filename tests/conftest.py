import os

os.environ.setdefault("JAX_PLATFORMS", "cpu")
# XLA's CPU fusion emitters double MJX compile times here (measured: mjx.step of Hopper 17.5 s ->
# 8.1 s on 2 cores) for the same run time; the tests are dominated by compilation.
os.environ.setdefault("XLA_FLAGS", "--xla_cpu_use_fusion_emitters=false "
                      "--xla_cpu_parallel_codegen_split_count=1")
