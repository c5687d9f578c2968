# The README's commands. `make demo` and `make test` each set up .venv on first use.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# Headless offscreen rendering through OSMesa (Debian package libosmesa6) where it is installed;
# elsewhere MuJoCo's default backend, and the rendering tests skip saying why.
ifneq ($(shell ldconfig -p 2>/dev/null | grep -c libOSMesa),0)
export MUJOCO_GL ?= osmesa
endif

.PHONY: demo test lint typecheck pytest bench slow clean

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	# constraints.txt pins the CPU wheel of torch; the project itself keeps an open range.
	$(BIN)/python -m pip install --quiet -c constraints.txt -e ".[dev,minirocket,onnx,teleop,minari,ray]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/glovebox demo

test: lint typecheck pytest

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

typecheck: $(STAMP)
	$(BIN)/mypy

# Two test processes, a test file each at a time (its module fixtures computed once).
XDIST := -n 2 --dist loadfile

pytest: $(STAMP)
	$(BIN)/python -m pytest $(XDIST) --durations=15

slow: $(STAMP)
	$(BIN)/python -m pytest $(XDIST) -m slow --durations=15

bench: $(STAMP)
	$(BIN)/python benchmarks/env_step_throughput.py

clean:
	rm -rf $(VENV) glovebox_demo .pytest_cache .mypy_cache .ruff_cache *.egg-info
