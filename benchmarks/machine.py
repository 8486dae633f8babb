"""Shared by the benchmark scripts: the machine a benchmark ran on, named for RESULTS.md (CPU
model and cores, or the GPU), and the printing/writing of the table they make."""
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


def emit(lines, out=None) -> str:
  """Prints the markdown ``lines`` and, with ``out``, writes them there; returns the text."""
  text = "\n".join(lines) + "\n"
  print(text, flush=True)
  if out:
    with open(out, "w") as f:
      f.write(text)
  return text
