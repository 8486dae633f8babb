"""The train command's KEY=VALUE options (--condition, --env-option): parsed, each key given
once, values range-checked, and no condition key that its own flag also sets."""
from __future__ import annotations

import dataclasses

from envdesign_jax.factors import EnvParams, check_values
from envdesign_jax.td3 import TD3Config
from envdesign_jax.td3.config import TRACED_FIELDS, check_agent_values

_DEFAULTS = TD3Config()


def parse_value(text: str):
  """A value as typed: true/false, an int, a float, or the text itself."""
  low = text.lower()
  if low in ("true", "false"):
    return low == "true"
  for cast in (int, float):
    try:
      return cast(text)
    except ValueError:
      pass
  return text


def parse_pairs(items, what):
  """``KEY=VALUE[,KEY=VALUE]`` items as one dict; a malformed or repeated key exits naming it."""
  out = {}
  for item in items or []:
    for part in item.split(","):
      if "=" not in part:
        raise SystemExit(f"error: {what} {item!r}: expected KEY=VALUE[,KEY=VALUE], got {part!r}")
      k, v = part.split("=", 1)
      k = k.strip().replace("-", "_")
      if k in out:
        raise SystemExit(f"error: {what}: {k} given twice ({item!r}): give each key once")
      out[k] = parse_value(v.strip())
  return out


def parse_conditions(p, a, env_kwargs: dict, eval_kwargs: dict, check_env: bool) -> list[dict]:
  """The --condition flags: each a dict, keys given once, values in range (env factors and
  agent fields), no key also set by its own flag (--kappa 0.5 --condition kappa=0.2)."""
  env_names = {f.name for f in dataclasses.fields(EnvParams)}
  out = []
  for item in a.condition or []:
    try:
      c = parse_pairs([item], "--condition")
    except SystemExit as e:
      p.error(str(e.code).removeprefix("error: "))
    for k, v in c.items():
      bare = k[5:] if k.startswith("eval_") else k
      try:
        if check_env and bare in env_names:
          check_values({bare: v})
        elif k in TRACED_FIELDS:
          check_agent_values({k: v})
      except ValueError as e:
        p.error(f"--condition {item!r}: {e}")
      flag = flag_value(a, k, env_kwargs, eval_kwargs)
      if flag is not None:
        p.error(f"--condition {item!r} sets {k}, which {flag} sets too: set {k} one way "
                "(its flag for every condition, or in each --condition)")
    if c in out:
      p.error(f"--condition {item!r} given twice: give each condition once")
    out.append(c)
  return out


def flag_value(a, key: str, env_kwargs: dict, eval_kwargs: dict) -> str | None:
  """The flag (as given) that sets condition key ``key`` for every condition, or None."""
  dash = key.replace("_", "-")
  if key in env_kwargs:
    return f"--{dash} {env_kwargs[key]}"
  if key.startswith("eval_") and key[5:] in eval_kwargs:
    return f"--{dash} {eval_kwargs[key[5:]]}"
  if key in ("actor_lr", "critic_lr") and a.lr is not None:
    return f"--lr {a.lr}"
  if key in TRACED_FIELDS and getattr(a, key) != getattr(_DEFAULTS, key):
    return f"--{dash} {getattr(a, key)}"
  return None
