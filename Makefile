# Two entry points for a fresh machine (see README.md). Both create ./.venv if missing.
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: setup run test lint

$(BIN)/python:
	$(PY) -m venv $(VENV)
	# CPU build of torch where no NVIDIA GPU is present (a plain `torch` pulls the multi-GB CUDA build)
	if ! command -v nvidia-smi >/dev/null 2>&1; then $(BIN)/pip install -q "torch==2.13.0"; fi

setup: $(BIN)/python
	$(BIN)/pip install -q -e ".[test,dev]"

run: setup
	$(BIN)/python -m torch_mppi.run $(ARGS)

test: setup
	$(BIN)/python -m pytest $(PYTEST_ARGS)

lint: setup
	$(BIN)/ruff check torch_mppi tests experiments
