# Set-up is idempotent and quick when nothing changed: the venv, the dependencies and the release
# build of the extension are each redone only when their inputs change.
VENV    := .venv
PY      := $(VENV)/bin/python
STAMPS  := .stamps
RUST_SRC := $(shell find env/src python/src -name '*.rs') Cargo.toml env/Cargo.toml python/Cargo.toml
export VIRTUAL_ENV := $(abspath $(VENV))
export PATH := $(abspath $(VENV))/bin:$(PATH)

.PHONY: setup run test test-rust test-python stubtest lint bench reproduce compare train tune clean

setup: $(STAMPS)/ext

$(PY):
	python3 -m venv $(VENV)

$(STAMPS)/tools: | $(PY)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q "maturin>=1.5,<2"
	@mkdir -p $(STAMPS) && touch $@

# maturin develop builds the extension with the `dist` profile (Cargo.toml: fat LTO, as users get it)
# and installs the package (editable: the Python sources are used in place) with its dependencies
# and the test extras.
$(STAMPS)/ext: $(STAMPS)/tools pyproject.toml $(RUST_SRC)
	$(VENV)/bin/maturin develop --profile dist -q -E test
	@touch $@

# The main job: every registered controller and every shipped model on the test split (the default
# randomization, seeds 0-4), ranked, through `isobridge bench` (about 2 min measured in a fresh clone on 2 cores with nothing else running; 12 min beside a training run).
run: setup
	$(VENV)/bin/isobridge bench --all

test: setup lint test-rust test-python stubtest

# Lints and docs are part of the test: warnings fail it.
lint:
	cargo clippy -q --release -p isobridge-env -p isobridge-python --all-targets -- -D warnings
	RUSTDOCFLAGS="-D warnings" cargo doc -q --no-deps -p isobridge-env

test-rust:
	cargo test --release -p isobridge-env

# The tests' Rust examples reuse the Rust tests' build (the release profile).
test-python: setup
	ISOBRIDGE_CARGO_PROFILE=release $(PY) -m pytest -q

stubtest: setup
	$(PY) -m mypy.stubtest isobridge._core

# The paper's tables and figures, side by side with ours, into experiments/results/paper/ (a few minutes):
# the actuator's white-noise identification and calibration first, then the tables, the map and the figures.
reproduce: setup
	$(PY) experiments/paper/identify_actuator.py
	$(PY) experiments/paper/calibrate_actuator.py
	$(PY) experiments/paper/reproduce.py

# The controller comparison on the test split: baselines and every model under baselines/models/
# (about 10 min on 2 cores: every contender twice, on the calibrated actuator and the pure delay); writes experiments/results/comparison/ (RESULTS.md) and the design-study table.
compare: setup
	$(PY) experiments/comparison/comparison.py
	$(PY) experiments/comparison/designs.py
	$(PY) experiments/comparison/jitter.py

# Train the shipped models (PPO and SAC x seeds 0-2, two runs at a time; see baselines/README.md).
train: setup
	$(PY) baselines/train_all.py

# Re-tune the classical baselines' gains on the validation split and ship them with the package (about a minute).
tune: setup
	$(PY) baselines/tune_classical.py --install

# Vectorized-rollout benchmark (a few minutes); rewrites the README's Speed table from what it measured.
bench: setup
	cargo build -q --profile dist -p isobridge-env --example bench_batch
	$(PY) experiments/benchmarks/bench_vector.py --update-readme
	$(PY) experiments/benchmarks/bench_accuracy.py --update-readme
	$(PY) experiments/benchmarks/bench_ceiling.py --update-readme

clean:
	rm -rf $(STAMPS) target
