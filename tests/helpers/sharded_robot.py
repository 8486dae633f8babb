"""Run in a fresh process with XLA_FLAGS=--xla_force_host_platform_device_count=2 by
tests/run/test_sharding.py: a tiny Hopper TD3 run (real MJX data, zero-size arrays included) as
seeds [0, 1] on 1 device, as the lone seed 1 on 1 device, and as seeds [0, 1] on 2 devices
(resumed there from a checkpoint); prints a JSON of each run's per-seed curves and logs."""
import json
import sys

import jax

from envdesign_jax import run
from envdesign_jax.td3 import TD3Config

out_dir = sys.argv[1]
cfg = TD3Config(total_steps=400, start_steps=200, eval_every=200, eval_episodes=1,
                eval_max_steps=20, hidden_sizes=(16, 16), batch_size=16)
result = {"n_devices_visible": len(jax.devices())}


def train(name, seeds, n_devices, **kw):
  logs = []
  r = run.train_run("hopper", cfg, seeds=seeds, run_dir=f"{out_dir}/{name}", segment_evals=1,
                    devices=jax.devices()[:n_devices], log=logs.append, **kw)
  df = r.curves.sort_values(["seed", "env_steps"])
  result[name] = {str(s): {"test_return": g.test_return.tolist(),
                           "critic_loss": g.critic_loss.fillna(0.0).tolist()}
                  for s, g in df.groupby("seed")}
  result[name]["log"] = "\n".join(logs)


train("pair_1dev", [0, 1], 1, checkpoint=False)
train("lone_1dev", [1], 1, checkpoint=False)
train("pair_2dev", [0, 1], 2, max_periods=1)          # stops after a checkpoint ...
train("pair_2dev", [0, 1], 2)                         # ... and resumes on 2 devices
print("RESULT " + json.dumps(result))
