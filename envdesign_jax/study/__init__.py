"""The study, section by section (issue 14): each section of the paper as one command that
trains its conditions (a run shared by sections trained once, one program per static group),
draws its figure and writes its table and README; ``python -m envdesign_jax.study --list``."""
from envdesign_jax.study.runner import run_sections
from envdesign_jax.study.sections import SECTIONS, Condition, Section, get_sections
from envdesign_jax.study.train import Settings

__all__ = ["SECTIONS", "Condition", "Section", "Settings", "get_sections", "run_sections"]
