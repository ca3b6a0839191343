# Two entry points (see README): `make run` (main job) and `make test` (every test).
# Both create the virtual environment at .venv and build the Rust extension in release mode.

VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.maturin-installed
export VIRTUAL_ENV := $(abspath $(VENV))

.PHONY: setup run test test-rust test-python

$(STAMP):
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet "maturin>=1.7,<2"
	touch $(STAMP)

# Builds drift_env._core (release) and installs the package with its test and training extras.
setup: $(STAMP)
	$(VENV)/bin/maturin develop --release --extras test,train

# The main job: shipped PPO policies vs the sliding-mode controller on the evaluation suite.
run: setup
	$(PY) -m training.evaluate

test-rust:
	cargo test --release -p drift-core

test-python: setup
	$(PY) -m pytest

test: test-rust test-python
