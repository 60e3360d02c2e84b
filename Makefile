# One-command set-up on a fresh machine: each target creates the local virtual environment it needs.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: run test build benchmark clean os-deps

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

## run: the main job (both paper scenes x DLISMC, PID, DLPID with the paper's, hand-tuned and auto-tuned
## gains, every controller compensating the reaction torque: the matrix of docs/REPRODUCTION.md; figures
## and metrics in results/)
run: $(STAMP)
	$(BIN)/auv-cosim build
	$(BIN)/auv-cosim compare --presets paper tuned auto --set controller.compensate_reaction_torque=true --out results

## os-deps: libtbb12, which Ecos's native library (ecospy, a test dependency) needs; with apt-get where it can
os-deps:
	@ldconfig -p | grep -q 'libtbb\.so\.12' || { command -v apt-get >/dev/null && \
	  { apt-get install -y -q libtbb12 >/dev/null 2>&1 || \
	    { apt-get update -q >/dev/null 2>&1 && apt-get install -y -q libtbb12 >/dev/null 2>&1; }; }; } || \
	  echo "warning: libtbb12 is not installed: the Ecos test will be skipped"

## test: the whole test suite
test: $(STAMP) os-deps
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
