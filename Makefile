# One venv under .venv holds everything; `make test` and `make run` install it first when needed.
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install run test test-all check-wheel parity assets bench clean

$(STAMP): pyproject.toml setup.py
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[parity,dev]'
	touch $(STAMP)

install: $(STAMP)

# The main job: a small TD3 training run (CPU by default, finishes in minutes) -> runs/default/
run: $(STAMP)
	$(BIN)/python -m envdesign_jax.train

# The tests CI runs (skips those marked slow), after the linter; first the system libraries of
# the headless render tests (EGL, tools/install_sysdeps.sh). Two workers (pytest-xdist; CI has
# 2 cores and the tests are dominated by single-threaded XLA compiles), one test file each at a
# time so that a file's shared compiled fixtures are built once, the long files first (the
# order is tests/conftest.py's LONG_FILES_FIRST).
test: $(STAMP)
	bash tools/install_sysdeps.sh
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q -n 2 --dist loadfile --no-loadscope-reorder --durations=30

# The wheel as a user installs it: built, installed (not editable) with its dependencies into a
# fresh venv outside the repository and tried there (tools/check_wheel.sh; CI runs it).
check-wheel:
	bash tools/check_wheel.sh $(PY)

# Everything, the slow learning tests included.
test-all: $(STAMP)
	$(BIN)/python -m pytest -q -m ''

# Ports vs the PyBullet originals, all five robots -> PARITY.md
parity: $(STAMP)
	$(BIN)/python -m envdesign_jax.parity --all --out PARITY.md

# Rebuild assets/*.xml from the PyBullet originals.
assets: $(STAMP)
	$(BIN)/python -m tools.build_assets

bench: $(STAMP)
	$(BIN)/python -m benchmarks.env_throughput

clean:
	rm -rf $(VENV) .pytest_cache
