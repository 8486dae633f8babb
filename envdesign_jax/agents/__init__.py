"""The agents: TD3 (networks, losses, update, the jitted training program), the JAX replay
buffer, the host runner (run folders, checkpoints, resume) and probe envs with known answers."""
from envdesign_jax.agents.td3 import (AgentParams, AgentState, Networks, RunnerState,
                                      TD3, TD3Config, TrainOutput, agent_params, make_train,
                                      actor_update, critic_update, td3_target,
                                      update)

__all__ = ["AgentParams", "AgentState", "Networks", "RunnerState", "TD3",
           "TD3Config", "TrainOutput", "agent_params", "make_train", "td3_target", "update",
           "actor_update", "critic_update"]
