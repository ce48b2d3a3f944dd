# Set-up is idempotent and quick when nothing changed: the venv, the dependencies and the build of
# the extension are each redone only when their inputs change.
VENV    := .venv
PY      := $(VENV)/bin/python
STAMPS  := .stamps
RUST_SRC := $(shell find env/src env/tests env/examples python/src -name '*.rs') Cargo.toml env/Cargo.toml python/Cargo.toml
export VIRTUAL_ENV := $(abspath $(VENV))
export PATH := $(abspath $(VENV))/bin:$(PATH)
# The Cargo profile of the extension: `dist` (fat LTO, one codegen unit) for what users run, 1.2x the
# release profile's rate with the exact Wen map (Cargo.toml). The tests build everything with
# `release` instead: the same numbers (no fast-math either way), one build of the core for the
# extension, the Rust tests, the lints and the examples, in a third of the time.
PROFILE ?= dist
test lint test-rust test-python stubtest: PROFILE = release
# The binding crate joins every cargo build, so that the dependencies are built with the features the
# extension's build gives them (else cargo builds the core a second time).
PKGS    := -p isobridge-env -p isobridge-python

.PHONY: setup run test test-rust test-python stubtest lint bench reproduce compare train tune clean

# With the release profile the Rust tests compile while pip installs (two jobs: pip waits on the
# network, cargo on the cores).
setup:
	$(if $(filter release,$(PROFILE)),@$(MAKE) --no-print-directory -j2 $(STAMPS)/deps $(STAMPS)/rust-release PROFILE=release)
	@$(MAKE) --no-print-directory $(STAMPS)/ext-$(PROFILE) PROFILE=$(PROFILE)

$(PY):
	python3 -m venv $(VENV)

# maturin, the package's dependencies and its test extras, as pyproject.toml lists them.
$(STAMPS)/deps: pyproject.toml | $(PY)
	@mkdir -p $(STAMPS)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -c "import tomllib; p = tomllib.load(open('pyproject.toml', 'rb'))['project']; \
	  print('\n'.join(['maturin>=1.5,<2', *p['dependencies'], *p['optional-dependencies']['test']]))" > $(STAMPS)/requirements.txt
	$(PY) -m pip install -q -r $(STAMPS)/requirements.txt
	@touch $@

# The Rust core, its tests and examples, compiled (not run).
$(STAMPS)/rust-release: $(RUST_SRC)
	@mkdir -p $(STAMPS)
	cargo test -q --release $(PKGS) --no-run
	@touch $@

# maturin develop builds the extension with $(PROFILE) and installs the package (editable: the Python
# sources are used in place). One extension is installed at a time: its stamp is the only one.
$(STAMPS)/ext-$(PROFILE): $(STAMPS)/deps $(RUST_SRC)
	$(VENV)/bin/maturin develop --profile $(PROFILE) -q
	@rm -f $(STAMPS)/ext-* && touch $@

# The main job: every registered controller and every shipped model on the test split (the default
# randomization, seeds 0-4), ranked, through `isobridge bench`: 3 m 29 s on 2 cores after the set-up (the
# default `table` actuator's 5 ms computer: twice the control steps of the former 10 ms per episode).
run: setup
	$(VENV)/bin/isobridge bench --all

# pytest leaves a core idle much of the time (many of its tests are one Python process), so the lints,
# the Rust tests and the stub check run beside it; each one's output is printed when it ends.
test: setup
	@$(MAKE) --no-print-directory -j2 --output-sync=target test-python lint test-rust stubtest PROFILE=release

# Lints and docs are part of the test: warnings fail it.
# `+`: cargo takes its jobs from make's jobserver (without it, under `make -j2`, cargo warns that
# it cannot reach it).
lint:
	+cargo clippy -q --profile $(PROFILE) $(PKGS) --all-targets -- -D warnings
	+RUSTDOCFLAGS="-D warnings" cargo doc -q --no-deps -p isobridge-env

test-rust: setup
	+cargo test -q --profile $(PROFILE) $(PKGS)

# The tests' Rust examples reuse the same build.
test-python: setup
	ISOBRIDGE_CARGO_PROFILE=$(PROFILE) $(PY) -m pytest -q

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

# OpenSees for the accuracy benchmark: openseespy needs Python >= 3.12 and the project runs on 3.11,
# so it gets an environment of its own, made when such a Python is on the PATH (else skipped, said).
# OPENSEES_PY=/path/to/python3.12 names one; else the first of python3.13, python3.12 that runs.
OPENSEES_PY ?=
$(STAMPS)/opensees:
	@mkdir -p $(STAMPS)
	@py="$(OPENSEES_PY)"; for c in python3.13 python3.12; do [ -n "$$py" ] && break; $$c -c "" 2>/dev/null && py=$$c; done; \
	if [ -n "$$py" ]; then $$py -m venv .venv-opensees && .venv-opensees/bin/pip install -q openseespy numpy && touch $@; \
	else echo "no python3.12 or python3.13 runs here: bench_accuracy.py will say OpenSees was not measured (OPENSEES_PY=... names one)"; fi

# The speed and accuracy benchmarks (about 40 minutes: the NumPy script's scan down to 10 us and
# OpenSees are most of it); rewrites the README's Speed table and docs/SPEED.md's sections.
bench: setup $(STAMPS)/opensees
	cargo build -q --profile $(PROFILE) $(PKGS) --example bench_batch
	$(PY) experiments/benchmarks/bench_vector.py --update-readme
	$(PY) experiments/benchmarks/bench_accuracy.py --update-readme
	$(PY) experiments/benchmarks/bench_ceiling.py --update-readme

clean:
	rm -rf $(STAMPS) target .venv-opensees
