"""Shared by the benchmark scripts: the machine a benchmark ran on, named for RESULTS.md (CPU
model, cores and vector ISA, or the GPU), and the printing/writing of the table they make."""


def machine_name() -> str:
  import jax
  d = jax.devices()[0]
  if d.platform == "cpu":
    from envdesign_jax.run.run_info import cpu_info
    cpu = cpu_info()
    isa = f"; {', '.join(cpu['isa'])}" if cpu["isa"] else ""
    return f"CPU: {cpu['model'] or 'cpu'} ({cpu['cores']} cores{isa})"
  return f"GPU: {d.device_kind} (x{jax.device_count()})"


def emit(lines, out=None) -> str:
  """Prints the markdown ``lines`` and, with ``out``, writes them there; returns the text."""
  text = "\n".join(lines) + "\n"
  print(text, flush=True)
  if out:
    with open(out, "w") as f:
      f.write(text)
  return text
