"""Run in a fresh process with XLA_FLAGS=--xla_force_host_platform_device_count=4 by
tests/run/test_sharding.py: the same TD3 sweep (toy env, 2 conditions x 3 seeds) on 1, 2 and 4
devices; prints a JSON of each run's per-seed curves, the devices used and the split."""
import json
import sys

import jax
import numpy as np

from envdesign_jax import run
from envdesign_jax.td3 import TD3Config
from tests.helpers.toy_envs import make_toy

out_dir = sys.argv[1]
cfg = TD3Config(total_steps=400, start_steps=100, eval_every=100, eval_episodes=2,
                hidden_sizes=(16, 16), batch_size=16)
conds = [{"action_scale": 1.0}, {"action_scale": 0.5}]
result = {"n_devices_visible": len(jax.devices())}
for n in (1, 2, 4):
  logs = []
  r = run.train_run(make_toy("point_mass"), cfg, seeds=[0, 1, 2], run_dir=f"{out_dir}/d{n}",
                    conditions=conds, segment_evals=2, checkpoint=(n == 4),
                    devices=jax.devices()[:n], log=logs.append)
  df = r.curves.sort_values(["condition", "seed", "env_steps"])
  leaf = jax.tree.leaves(r.state.agent.actor)[0]
  result[str(n)] = {"test_return": df.test_return.tolist(), "critic_loss":
                    np.nan_to_num(df.critic_loss.to_numpy()).tolist(),
                    "log": logs[0], "state_shape": list(leaf.shape),
                    "state_devices": len(leaf.devices())}
# a run stopped after 2 periods on 4 devices (3 seeds + 1 padding) resumes on 2 devices
# (3 seeds + 1 padding, laid out differently) and on 1 (no padding) with the same curves
for n_resume in (2, 1):
  d = f"{out_dir}/resume_to_{n_resume}"
  run.train_run(make_toy("point_mass"), cfg, seeds=[0, 1, 2], run_dir=d, conditions=conds,
                segment_evals=2, devices=jax.devices(), max_periods=2, log=None)
  logs = []
  r = run.train_run(make_toy("point_mass"), cfg, seeds=[0, 1, 2], run_dir=d, conditions=conds,
                    segment_evals=2, devices=jax.devices()[:n_resume], log=logs.append)
  df = r.curves.sort_values(["condition", "seed", "env_steps"])
  with open(f"{d}/timing.json") as f:
    periods = json.load(f)["periods_this_call"]
  result[f"resumed_on_{n_resume}"] = {"test_return": df.test_return.tolist(),
                                      "log": "\n".join(logs), "periods_this_call": periods}
print("RESULT " + json.dumps(result))
