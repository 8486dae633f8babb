"""``python -m envdesign_jax.parity``: the parity report (parity/report.py)."""
import sys

from envdesign_jax.parity.report import main

sys.exit(main())
