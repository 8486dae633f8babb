"""Compiling a run's programs ahead, while another run trains.

A study call trains its programs one after another, and each first compiles (about 60-90 s on
a GPU, experiments/gpu/README.md) while the card idles. ``compile_ahead`` takes train_run's
arguments, builds the same program and inputs (runner.program_inputs: the program is shared
within the process, run.programs.get_program) and compiles its evaluation-period function,
and the init and step-0 evaluation programs a fresh run starts with, into the program's cache
(BatchedProgram.compile, keyed by the shapes), so the train_run that follows finds them
compiled. ``Ahead`` runs it on one background thread: XLA compiles with the Python lock
released, and a training run spends its time waiting on the device, so on a machine with cores
to spare the compile costs the run in progress little; the study starts it once the run in
progress has compiled its own (study.train._Begin: two compiles at once each took about twice
as long on an H100). (Until 2026-12-22 the init and step-0 evaluation programs compiled when
the run started; on a CPU they take about 60 % of the period program's compile: Hopper 14 s +
48 s against 106 s.) On a GPU, XLA's autotuning times candidate kernels while the other
program trains, so it may pick other kernels than a compile on an idle card would (a run
compiled ahead is bit for bit one that compiled itself on the CPU: tests/run/test_ahead.py). A
compile under way when the process ends is waited for at exit (the pool's thread), at most one
compile's time.
"""
from __future__ import annotations

import concurrent.futures
import time

from envdesign_jax.run.runner import program_inputs


def compile_ahead(env, config, seeds=(0,), env_kwargs=None, eval_kwargs=None, conditions=None,
                  curriculum=None, representation=None, devices=None) -> float:
  """Compiles the programs of ``train_run(env, config, seeds, ...)`` with these arguments (the
  evaluation period, init and the step-0 evaluation); returns the seconds it took (0.0: they
  were compiled already)."""
  *_, prog, (tp, ep, ap), _, keys = program_inputs(
      env, config, seeds, env_kwargs, eval_kwargs, conditions, curriculum, representation,
      devices)
  return prog.compile(prog.template(keys, tp), tp, ep, ap, keys=keys)


class Ahead:
  """One background compile at a time: ``start(name, **kwargs)`` (compile_ahead's arguments)
  and ``wait(name)`` (what happened, in words, and the compile's seconds). A failed compile
  is reported, not raised: the run then compiles (and fails) itself, with its own error."""

  def __init__(self):
    self._pool = concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="compile-ahead")
    self._jobs: dict = {}

  def start(self, name: str, **kwargs) -> None:
    if name not in self._jobs:
      self._jobs[name] = self._pool.submit(compile_ahead, **kwargs)

  def wait(self, name: str) -> tuple[str, float | None] | None:
    """(what happened, in words; the compile's seconds, None if it failed), or None if
    ``name`` was not started."""
    if name not in self._jobs:
      return None
    fut = self._jobs.pop(name)
    waited = time.time()
    try:
      took = fut.result()
    except Exception as e:  # noqa: BLE001 - reported; the run compiles itself
      return f"compile ahead failed ({type(e).__name__}: {e}); it compiles now", None
    held = time.time() - waited
    return (f"compiled ahead in {took:.1f} s, beside the run before it"
            + (f" (waited {held:.1f} s for it)" if held >= 0.1 else "")), took

  def close(self) -> None:
    """Drops what has not started; a compile under way finishes on its thread (and is kept)."""
    self._pool.shutdown(wait=False, cancel_futures=True)
