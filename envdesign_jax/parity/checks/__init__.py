"""The six parity checks, one module each; every ``check_*`` returns a list of ``rows.Row``."""
from envdesign_jax.parity.checks.contact import check_contact
from envdesign_jax.parity.checks.free_flight import check_free_flight
from envdesign_jax.parity.checks.model import check_model
from envdesign_jax.parity.checks.reset import check_reset
from envdesign_jax.parity.checks.transitions import check_transitions

__all__ = ["check_contact", "check_free_flight", "check_model", "check_reset",
           "check_transitions"]
