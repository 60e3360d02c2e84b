# One-command set-up on a fresh machine: each target creates the local virtual environment it needs.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: run test build benchmark clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

## run: the main job (both paper scenes x DLISMC, PID, DLPID; figures and metrics in results/)
run: $(STAMP)
	$(BIN)/auv-cosim build
	$(BIN)/auv-cosim compare --presets paper tuned --out results

## test: the whole test suite
test: $(STAMP)
	$(BIN)/python -m pytest -q

build: $(STAMP)
	$(BIN)/auv-cosim build

## benchmark: speed and memory of the master and of sweeps (prints figures; asserts nothing)
benchmark: $(STAMP)
	$(BIN)/python benchmarks/startup_benchmark.py
	$(BIN)/python benchmarks/master_benchmark.py
	$(BIN)/python benchmarks/sweep_throughput.py

clean:
	rm -rf build results
