"""Live progress of a training run: the terminal line (with an ETA), the ``progress_fn`` hook and
a TensorBoard writer with one series per (condition, seed).

``progress_fn(env_steps, metrics)`` (brax's convention) is called once per evaluation, in order,
as soon as its segment's metrics reach the host (the step-0 evaluation included; a resumed run
reports only its new evaluations). ``metrics`` maps each name of run.curves.METRIC_COLUMNS but
env_steps to a numpy array [n_conditions, n_seeds] (the run's conditions and seeds in order),
and episode_returns / episode_lengths to [n_conditions, n_seeds, eval_episodes].
"""
from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence

import numpy as np

from envdesign_jax.run.conditions import condition_label

TB_METRICS = ("test_return", "test_return_std", "test_length", "train_return", "critic_loss",
              "actor_loss")


def format_eta(seconds: float) -> str:
  """'1h02m', '3m05s', '42s'."""
  if not math.isfinite(seconds) or seconds < 0:
    return "?"
  s = int(round(seconds))
  if s >= 3600:
    return f"{s // 3600}h{s % 3600 // 60:02d}m"
  if s >= 60:
    return f"{s // 60}m{s % 60:02d}s"
  return f"{s}s"


def eta_seconds(elapsed_s: float, periods_ran: int, periods_left: int) -> float:
  """The time left at this call's pace so far (compile excluded): elapsed / ran * left."""
  if periods_left <= 0:
    return 0.0
  return elapsed_s / periods_ran * periods_left if periods_ran > 0 else math.inf


def report(progress_fn: Callable | None, stacked: dict):
  """Calls ``progress_fn(env_steps, metrics)`` for each evaluation of ``stacked`` (name ->
  [n_evals, n_conditions, n_seeds, ...] numpy)."""
  if progress_fn is None:
    return
  for e in range(len(stacked["env_steps"])):
    m = {k: np.asarray(v[e]) for k, v in stacked.items() if k != "env_steps"}
    progress_fn(int(np.asarray(stacked["env_steps"][e]).flat[0]), m)


class TensorBoardProgress:
  """A progress_fn writing TensorBoard event files: one run folder per (condition, seed),
  ``log_dir/<condition>/seed<seed>``, with the scalars of TB_METRICS against env steps (NaN ones,
  e.g. losses before the first update, skipped), so TensorBoard overlays the seeds of every
  condition in one chart per metric. Call ``close()`` at the end."""

  def __init__(self, log_dir: str, conditions: Sequence[dict], seeds: Sequence[int],
               metrics: Sequence[str] = TB_METRICS):
    # tensorboardX: the optional "logs" extra, imported only when TensorBoard logs are asked for
    try:
      from tensorboardX import SummaryWriter
    except ImportError as e:
      raise ValueError("--log tensorboard needs tensorboardX: pip install -e '.[logs]'") from e
    self.metrics = tuple(metrics)
    self.writers = {}
    for i, c in enumerate(conditions or [{}]):
      for j, s in enumerate(seeds):
        path = os.path.join(log_dir, condition_label(c).replace("/", "_"), f"seed{int(s)}")
        self.writers[i, j] = SummaryWriter(path)

  def __call__(self, env_steps: int, metrics: dict):
    for (i, j), w in self.writers.items():
      for k in self.metrics:
        if k in metrics:
          v = float(np.asarray(metrics[k])[i, j])
          if math.isfinite(v):
            w.add_scalar(k, v, int(env_steps))
      w.flush()

  def close(self):
    for w in self.writers.values():
      w.close()

