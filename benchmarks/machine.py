"""The machine a benchmark ran on, named for RESULTS.md (CPU model and cores, or the GPU)."""
import os
import platform


def machine_name() -> str:
  import jax
  d = jax.devices()[0]
  if d.platform == "cpu":
    model = platform.processor() or "cpu"
    try:
      with open("/proc/cpuinfo") as f:
        for line in f:
          if line.startswith("model name"):
            model = line.split(":", 1)[1].strip()
            break
    except OSError:
      pass
    return f"CPU: {model} ({os.cpu_count()} cores)"
  return f"GPU: {d.device_kind} (x{jax.device_count()})"
