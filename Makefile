# One-command set-up on a fresh machine: each target creates the local virtual environment it needs.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: run test test-fast lint build benchmark clean os-deps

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
	$(BIN)/auv-cosim compare --presets paper tuned auto --set controller.compensate_reaction_torque=true --out results --force

## os-deps: libtbb12, which Ecos's native library (ecospy, a test dependency) needs, and the MinGW-w64 cross
## compiler and Wine, which build and test the C twins' win64 DLLs; with apt-get where it can
WINDOWS_DEBS := gcc-mingw-w64-x86-64 wine64
os-deps:
	@ldconfig -p | grep -q 'libtbb\.so\.12' || { command -v apt-get >/dev/null && \
	  { apt-get install -y -q libtbb12 >/dev/null 2>&1 || \
	    { apt-get update -q >/dev/null 2>&1 && apt-get install -y -q libtbb12 >/dev/null 2>&1; }; }; } || \
	  echo "warning: libtbb12 is not installed: the Ecos test will be skipped"
	@{ command -v x86_64-w64-mingw32-gcc >/dev/null && { command -v wine64 >/dev/null || test -x /usr/lib/wine/wine64; }; } || \
	  { command -v apt-get >/dev/null && export DEBIAN_FRONTEND=noninteractive && \
	    { apt-get install -y -q --no-install-recommends $(WINDOWS_DEBS) >/dev/null 2>&1 || \
	      { apt-get update -q >/dev/null 2>&1 && apt-get install -y -q --no-install-recommends $(WINDOWS_DEBS) >/dev/null 2>&1; }; }; } || \
	  echo "warning: $(WINDOWS_DEBS) not installed: the C twins are built for linux64 only, the Windows tests skipped"

## test: the linter, then the whole test suite
test: $(STAMP) os-deps lint
	$(BIN)/python -m pytest -q

## test-fast: the linter, then the tests not marked slow (under a minute on 2 cores once the FMUs are built)
test-fast: $(STAMP) lint
	$(BIN)/python -m pytest -q -m "not slow"

## lint: ruff check and ruff format --check over the tree (rules and line length in pyproject.toml)
lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

build: $(STAMP)
	$(BIN)/auv-cosim build

## benchmark: speed and memory of the master and of sweeps (prints figures; asserts nothing)
benchmark: $(STAMP)
	$(BIN)/python benchmarks/startup_benchmark.py
	$(BIN)/python benchmarks/master_benchmark.py
	$(BIN)/python benchmarks/sweep_throughput.py

clean:
	rm -rf build results
