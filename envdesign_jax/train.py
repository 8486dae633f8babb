"""``python -m envdesign_jax.train``: the train command line (envdesign_jax.cli.train)."""
import sys

from envdesign_jax.cli.train import main

if __name__ == "__main__":
  sys.exit(main())
