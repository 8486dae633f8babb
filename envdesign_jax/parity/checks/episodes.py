"""Random-policy episodes in each engine and their rows (part of check 6): length, return, the
fraction of steps each foot is flagged, HalfCheetah's ``alive`` per step.

Both engines draw uniform actions in [-1, 1] (the same generator seeds, not the same draws: the
port runs batches of ``Port.PAD`` episodes). Flag fractions and alive are over all steps of all
episodes (the flags the step leaves, ``env.robot.feet_contact`` / ``EnvState.feet_contact``).
"""
from __future__ import annotations

import dataclasses

import jax
import numpy as np
from scipy.stats import ttest_ind

from envdesign_jax.parity import bridge as O
from envdesign_jax.parity import tolerances as T
from envdesign_jax.parity.rows import row


@dataclasses.dataclass
class Episodes:
  """``n`` random-policy episodes of one engine."""

  length: np.ndarray       # [n] steps
  ret: np.ndarray          # [n] undiscounted return
  flags: np.ndarray        # [n_feet] fraction of all steps each foot is flagged after the step
  alive: float             # mean alive term per step
  steps: int               # steps in all


def bullet_episodes(env, n, seed, max_steps) -> Episodes:
  """n episodes of the original under uniform random actions."""
  env.seed(seed)
  rng = np.random.default_rng(seed)
  lens, rets, flags, alive = [], [], [], []
  nact = len(env.robot.ordered_joints)
  for _ in range(n):
    O.reset(env)
    ret, t = 0.0, 0
    while t < max_steps:
      _, r, done, terms = O.step(env, rng.uniform(-1, 1, nact).astype(np.float32))
      ret += r
      t += 1
      flags.append(np.asarray(env.robot.feet_contact, np.float64))
      alive.append(terms[0])
      if done:
        break
    lens.append(t)
    rets.append(ret)
  return Episodes(np.array(lens), np.array(rets), np.mean(flags, axis=0), float(np.mean(alive)),
                  len(alive))


def port_episodes(pr, n, seed, max_steps) -> Episodes:
  """n port episodes under uniform random actions, batches of pr.PAD, stopping when all ended."""
  env = pr.env
  rng = np.random.default_rng(seed + 1)
  lens, rets = [], []
  flag_sum, alive_sum, steps = 0.0, 0.0, 0.0
  key = jax.random.PRNGKey(seed)
  for i in range(0, n, pr.PAD):
    k = min(pr.PAD, n - i)
    key, sub = jax.random.split(key)
    s = pr.reset_batch(jax.random.split(sub, pr.PAD))
    live = np.ones(pr.PAD)
    live[k:] = 0.0                     # padding episodes count nowhere
    ret, length = np.zeros(pr.PAD), np.zeros(pr.PAD)
    for _ in range(max_steps):
      a = rng.uniform(-1, 1, (pr.PAD, env.action_size)).astype(np.float32)
      s, o = pr.step_batch(s, a)
      r, term = np.asarray(o["reward"]), np.asarray(o["terminated"])
      ret += live * r
      length += live
      flag_sum = flag_sum + (live[:, None] * np.asarray(o["feet"])).sum(0)
      alive_sum += float((live * np.asarray(o["alive"])).sum())
      steps += live.sum()
      live = live * (1.0 - term)
      if not live.any():
        break
    lens.append(length[:k])
    rets.append(ret[:k])
  return Episodes(np.concatenate(lens), np.concatenate(rets), flag_sum / steps,
                  alive_sum / steps, int(steps))


def episode_rows(robot, feet, eb: Episodes, em: Episodes):
  """Rows comparing the engines' episodes, every one asserted but Welch's t."""
  n = len(eb.ret)
  rows = [row("6 contact", f"random policy: episode length, mean +- sd (n={n})",
              f"{eb.length.mean():.1f} +- {eb.length.std():.1f}",
              f"{em.length.mean():.1f} +- {em.length.std():.1f}",
              abs(eb.length.mean() - em.length.mean()) / max(eb.length.mean(), 1.0),
              T.EPISODE_LENGTH_REL)]
  t, p = ttest_ind(em.ret, eb.ret, equal_var=False) if n > 1 else (np.nan, np.nan)
  rows.append(row("6 contact", f"random policy: return, mean +- sd (relative; Welch t = {t:.2f}, "
                  f"p = {p:.2g}, reported)",
                  f"{eb.ret.mean():.2f} +- {eb.ret.std():.2f}",
                  f"{em.ret.mean():.2f} +- {em.ret.std():.2f}",
                  abs(eb.ret.mean() - em.ret.mean()) / max(abs(eb.ret.mean()), 1.0), T.RETURN_REL))
  for i, foot in enumerate(feet):
    rows.append(row("6 contact", f"random policy: fraction of steps {foot} flagged "
                    f"({eb.steps} / {em.steps} steps)",
                    f"{eb.flags[i]:.3f}", f"{em.flags[i]:.3f}", abs(eb.flags[i] - em.flags[i]),
                    T.FLAG_FRACTION_ABS))
  if robot == "halfcheetah":
    rows.append(row("6 contact", "random policy: alive per step (-1 while a shin/thigh is "
                    "flagged; note G)", f"{eb.alive:+.3f}", f"{em.alive:+.3f}",
                    abs(eb.alive - em.alive), T.ALIVE_PER_STEP_ABS))
  return rows
