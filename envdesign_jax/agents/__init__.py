"""The agents: TD3 (networks, losses, update, the jitted training program), the JAX replay
buffer, the host runner (run folders, checkpoints, resume) and probe envs with known answers."""
from envdesign_jax.agents.runner import evaluate_run, load_policies, train_run
from envdesign_jax.agents.td3 import (AgentParams, AgentState, Networks, RunnerState, TD3,
                                      TD3Config, TrainOutput, actor_update, agent_params,
                                      critic_update, make_train, td3_target, update)

__all__ = ["AgentParams", "AgentState", "Networks", "RunnerState", "TD3", "TD3Config",
           "TrainOutput", "actor_update", "agent_params", "critic_update", "evaluate_run",
           "load_policies", "make_train", "td3_target", "train_run", "update"]
