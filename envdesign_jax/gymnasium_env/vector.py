"""n locomotion envs in one jitted, vmapped program behind gymnasium's ``VectorEnv``.

Same-step autoreset (``metadata["autoreset_mode"] = AutoresetMode.SAME_STEP``): a sub-env whose
episode ends this step is reset within the step, so the returned observation is the new
episode's first; the episode's last observation is in ``infos["final_obs"]`` (an object array,
None where the episode goes on; mask ``infos["_final_obs"]``) and that step's info in
``infos["final_info"]``, as gymnasium's SyncVectorEnv reports them in this mode. The rewards,
terminations and truncations are those of the ending step.
"""
from __future__ import annotations

from typing import Any

import gymnasium
import jax
import jax.numpy as jnp
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from envdesign_jax.env.locomotion import make
from envdesign_jax.gymnasium_env import programs as P


class LocomotionVectorEnv(gymnasium.vector.VectorEnv):
  """``gymnasium.make_vec("envdesign_jax/HopperBulletEnv-v0", num_envs=n, kappa=0.5)``: n copies
  of the robot's port with the same factors, stepped by ``jax.vmap(env.autoreset_step)``.

  reset(seed=s) draws one jax key from ``np_random`` (seeded by s) and splits it over the n envs;
  later resets happen inside step, from each episode's own key (the pure env's autoreset_step).
  """

  metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

  def __init__(self, robot: str, num_envs: int = 1, render_mode: str | None = None, **factors):
    if not isinstance(num_envs, int) or isinstance(num_envs, bool) or num_envs < 1:
      raise ValueError(f"num_envs must be an int >= 1, got {num_envs!r}")
    if render_mode is not None:
      raise ValueError(f"the vector env does not render (render_mode must be None, got "
                       f"{render_mode!r}); render a single env: gymnasium.make(..., "
                       f"render_mode='rgb_array')")
    self.locomotion = make(robot, **factors)
    self.params = self.locomotion.params
    self.robot = self.locomotion.spec.name
    self._programs = P.programs(self.locomotion.config)
    self.num_envs = num_envs
    self.render_mode = None
    self.single_observation_space = P.observation_space(self.locomotion)
    self.single_action_space = P.action_space(self.locomotion)
    self.observation_space = batch_space(self.single_observation_space, num_envs)
    self.action_space = batch_space(self.single_action_space, num_envs)
    self._states = None

  def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
    super().reset(seed=seed)
    if options:
      raise ValueError(f"reset takes no options, got {sorted(options)}")
    keys = jax.random.split(P.rng_key(self.np_random), self.num_envs)
    self._states = self._programs.vreset(self.params, keys)
    return P.fresh_copy(self._states.obs), {}

  def step(self, actions):
    if self._states is None:
      raise RuntimeError("call reset() before step()")
    a = P.check_actions(actions, self.action_space.shape, self.robot)
    self._states, tr = self._programs.vstep(self.params, self._states, jnp.asarray(a))
    obs, tr = P.fresh_copy((self._states.obs, tr))
    terminated, truncated = tr.terminated > 0, tr.truncated > 0
    done = terminated | truncated
    # a sub-env reset this step reports the reset's info (none), its step's info in final_info
    infos: dict[str, Any] = {}
    for k, v in tr.info.items():
      infos[k], infos[f"_{k}"] = np.where(done, 0.0, v).astype(v.dtype), ~done
    if done.any():
      final_obs = np.full(self.num_envs, None, dtype=object)
      for i in np.flatnonzero(done):
        final_obs[i] = tr.obs[i].copy()
      final_info = {}
      for k, v in tr.info.items():
        final_info[k], final_info[f"_{k}"] = np.where(done, v, 0.0).astype(v.dtype), done.copy()
      infos.update(final_obs=final_obs, _final_obs=done.copy(), final_info=final_info,
                   _final_info=done.copy())
    return obs, tr.reward, terminated, truncated, infos
