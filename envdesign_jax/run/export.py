"""The policy export of a run folder (envdesign_jax.policy reads it): ``<run_dir>/policy/``
with actor.npz (the trained actors by parameter name, stacked [condition, seed, ...]) and
policy.json (env options, each condition's test-env factors, network shape, observation and
action layouts, the run's config.json). train_run writes it at the end of every call;

    python -m envdesign_jax.run.export RUN_DIR [--step N]

writes it from a checkpoint (the latest by default) of an older run folder.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys

import jax
import numpy as np

from envdesign_jax import policy as policy_lib
from envdesign_jax.run.checkpoint import manager
from envdesign_jax.run.conditions import condition_label, condition_params
from envdesign_jax.run.programs import load_policies
from envdesign_jax.td3 import TD3Config
from envdesign_jax.td3.repeat import condition_repeat


def export_policy(run_dir: str, actor, record: dict, env, env_steps: int) -> str:
  """Writes ``run_dir/policy/`` from ``actor`` (params with leading [condition, seed] axes,
  host or device arrays) and the run's ``record`` (config.json); ``env`` is the run's Env.
  Returns the folder. Runs with a pre-trained representation are refused (its frozen network
  is another run's and is not exported)."""
  if record.get("representation"):
    raise ValueError(f"{run_dir}: runs with a pre-trained representation "
                     f"({record['representation']}) are not exported")
  td3 = record["td3"]
  _, eval_params, _ = condition_params(env, TD3Config.from_dict(td3), record["eval_kwargs"],
                                       record["conditions"])
  names = [f.name for f in dataclasses.fields(eval_params)]
  # a held program's runs act every `repeat` env steps (td3.repeat): replay them in an env of
  # that action_repeat (policy.policy_env)
  held = int(td3.get("max_repeat", 0)) >= 1
  conditions = [{"label": condition_label(c), "condition": c,
                 "eval_factors": {k: float(np.asarray(getattr(eval_params, k))[i])
                                  for k in names},
                 "action_repeat": (condition_repeat(td3, c) if held
                                   else int(env.action_repeat))}
                for i, c in enumerate(record["conditions"])]
  info = {"format": policy_lib.FORMAT, "robot": record["robot"],
          "env_kwargs": record["env_kwargs"], "env_steps": int(env_steps),
          "seeds": list(record["seeds"]), "conditions": conditions,
          "obs_size": int(env.observation_size), "action_size": int(env.action_size),
          "observation_layout": policy_lib.observation_layout(env),
          "action_layout": policy_lib.action_layout(env),
          "eval_max_steps": record["eval_max_steps"],
          "network": {"hidden_sizes": list(td3["hidden_sizes"]), "extra_dims": td3["extra_dims"],
                      "hidden_activation": "relu", "output_activation": "tanh",
                      "extra_inputs": "the last extra_dims observation entries, concatenated "
                                      "to every layer's input",
                      "weights": "actor.npz, by name, [condition, seed, ...]"},
          "run_config": record}
  out = os.path.join(run_dir, policy_lib.POLICY_DIR)
  if jax.process_index() == 0:
    os.makedirs(out, exist_ok=True)
    flat = policy_lib.flatten_params(jax.device_get(actor))
    np.savez(os.path.join(out, "actor.npz"), **flat)
    with open(os.path.join(out, "policy.json"), "w") as f:
      json.dump(info, f, indent=1)
  return out


def stale_export(run_dir: str) -> str | None:
  """Why ``run_dir/policy/`` is not the run's latest state (its env_steps differ from the latest
  checkpoint's: a later call was interrupted or diverged after checkpointing), else None (also
  when the folder has no checkpoint: the export is then all there is)."""
  with open(os.path.join(run_dir, policy_lib.POLICY_DIR, "policy.json")) as f:
    info = json.load(f)
  if not os.path.isdir(os.path.join(run_dir, "checkpoints")):
    return None
  mngr = manager(run_dir)
  try:
    latest = mngr.latest_step()
  finally:
    mngr.close()
  if latest is None:
    return None
  steps = latest * int(info["run_config"]["td3"]["eval_every"])
  if info.get("env_steps") == steps:
    return None
  return (f"{run_dir}: policy/ is from env step {info.get('env_steps')}, the latest checkpoint "
          f"from {steps}")


def main(argv=None) -> int:
  p = argparse.ArgumentParser(prog="python -m envdesign_jax.run.export",
                              description="Export a run folder's trained actors to RUN_DIR/policy")
  p.add_argument("run_dir")
  p.add_argument("--step", type=int, default=None, help="checkpoint (default: the latest)")
  a = p.parse_args(argv)
  try:
    step = a.step
    if step is None:
      mngr = manager(a.run_dir)
      step = mngr.latest_step()
      mngr.close()
    td3, agent, record = load_policies(a.run_dir, step)
    out = export_policy(a.run_dir, agent.actor, record, td3.env,
                        step * td3.config.eval_every)
    print(f"{out}: checkpoint {step} ({step * td3.config.eval_every} env steps)")
  except ValueError as e:
    print(f"error: {e}", file=sys.stderr)
    return 2
  return 0


if __name__ == "__main__":
  sys.exit(main())
