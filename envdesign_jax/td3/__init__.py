"""TD3 (Fujimoto et al. 2018) as the study ran it, the whole training run one pure function.

config (TD3Config, AgentParams, PRESETS) -> networks -> losses -> buffer -> rollout -> program
(TD3, make_train); representation: frozen_representation. See td3.program for the program.
"""
from envdesign_jax.td3.buffer import Batch, Buffer
from envdesign_jax.td3.config import (
    PRESETS,
    STATIC_FIELDS,
    TRACED_FIELDS,
    AgentParams,
    Preset,
    TD3Config,
    agent_params,
)
from envdesign_jax.td3.losses import (
    AgentState,
    actor_update,
    critic_update,
    init_agent,
    not_done,
    td3_target,
)
from envdesign_jax.td3.networks import Networks
from envdesign_jax.td3.program import TD3, RunnerState, TrainOutput, make_train
from envdesign_jax.td3.representation import frozen_representation
from envdesign_jax.td3.rollout import run_episodes

__all__ = ["PRESETS", "STATIC_FIELDS", "TD3", "TRACED_FIELDS", "AgentParams", "AgentState",
           "Batch", "Buffer", "Networks", "Preset", "RunnerState", "TD3Config", "TrainOutput",
           "actor_update", "agent_params", "critic_update", "frozen_representation",
           "init_agent", "make_train", "not_done", "run_episodes", "td3_target"]
