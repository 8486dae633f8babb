"""The host side of runs: conditions, the batched (and sharded) program, checkpoints,
representation specs, curves, the runner (train_run), sweeps over static options (sweep) and
the evaluation of a saved run."""
from envdesign_jax.run.conditions import condition_label, condition_params
from envdesign_jax.run.evaluation import evaluate_run, start_keys
from envdesign_jax.run.programs import curriculum_specs, get_program, load_policies, make_env
from envdesign_jax.run.representation import resolve_representation
from envdesign_jax.run.runner import RunResult, train_run
from envdesign_jax.run.sharding import BatchedProgram, fetch
from envdesign_jax.run.sweep import Group, SweepResult, group_conditions, sweep

__all__ = ["BatchedProgram", "Group", "RunResult", "SweepResult", "condition_label",
           "condition_params", "curriculum_specs", "evaluate_run", "fetch", "get_program",
           "group_conditions", "load_policies", "make_env", "resolve_representation", "start_keys",
           "sweep", "train_run"]
