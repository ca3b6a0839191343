# Entry points (see README): `make run` (the main job), `make test-all` (every test),
# `make test` (the fast tier), `make lint`, and `make results` / `make sweep` / `make paper` /
# `make bench` (regenerate the measured pages under docs/ and results/).
# All create the virtual environment at .venv and build the Rust extension in release mode.

VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.maturin-installed
export VIRTUAL_ENV := $(abspath $(VENV))

.PHONY: setup setup-dist run test test-all test-rust test-python lint lint-rust lint-python results sweep paper bench wheel

$(STAMP):
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet "maturin>=1.7,<2"
	touch $(STAMP)

# Builds drift_env._core (release) and installs the package with its test, training, lint and sweep extras.
setup: $(STAMP)
	$(VENV)/bin/maturin develop --release --extras test,train,lint,sweep

# setup plus zig's linker (about 400 MB) for manylinux wheels: make wheel and its test need it.
setup-dist: setup
	$(VENV)/bin/maturin develop --release --extras test,train,lint,sweep,dist

# The main job: shipped PPO policies vs the sliding-mode controller on the evaluation suite.
run: setup
	$(PY) -m training.evaluate

# The fast tier (under 2 minutes on a set-up machine): no slow pytest, no ignored Rust tests.
test: setup
	cargo test --release -p drift-core
	$(PY) -m pytest -m "not slow"

# Every test, the slow tier included (what CI runs).
test-all: setup-dist
	cargo test --release -p drift-core -- --include-ignored
	$(PY) -m pytest

lint: lint-rust lint-python

lint-rust:
	cargo fmt --all --check
	cargo clippy --workspace --release --all-targets -- -D warnings
	RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --quiet

lint-python: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy
	$(PY) -m mypy.stubtest drift_env._core --allowlist .mypy-stubtest-allowlist

# The measured pages: evaluation (results/, docs/results.md), the courses (docs/courses.md), the paper's experiment
# (docs/paper/), the speed table (docs/speed.md).
results: setup
	$(PY) -m training.evaluate
	$(PY) -m training.courses
	$(PY) -m training.vehicles

# The evidence over seeds (3-4 hours on 2 cores: the 40 trials' records add up to 6.3 hours): 5 seeds of each config of the sweep as
# Ray tasks into results/sweep/, the median trial by validation score of each shipped config
# shipped, docs/sweep.md and the README's table, then docs/results.md for the shipped policies.
# Rerunning continues an interrupted sweep.
sweep: setup
	$(PY) -m training.sweep --ship
	$(PY) -m training.evaluate --sweep results/sweep
	$(PY) -m training.evaluate

paper: setup
	$(PY) -m training.reproduce_paper

bench: setup
	$(PY) -m benchmarks.run

# A wheel for the common manylinux baseline (glibc 2.17, x86_64) in dist/, linked with zig.
wheel: setup-dist
	PATH="$(abspath $(VENV))/bin:$$PATH" $(VENV)/bin/maturin build --release --zig --compatibility manylinux2014 -o dist
