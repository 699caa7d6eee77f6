# Set-up and run targets. `make test` and `make demo` each create the environment first.
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= egl

.PHONY: venv install test test-fast demo bench clean system-deps

system-deps:
	@# Headless rendering (software EGL); needs root, skipped quietly otherwise.
	@if command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = "0" ]; then \
	  dpkg -s libegl1 libegl-mesa0 libgl1 >/dev/null 2>&1 || \
	  (apt-get update -qq && apt-get install -y -qq libegl1 libegl-mesa0 libgl1 >/dev/null); \
	fi

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

$(STAMP): $(BIN)/python setup.cfg pyproject.toml
	@# torch pinned here: a local CPU build; an unpinned torch pulls a multi-GB CUDA build.
	$(BIN)/pip install -q torch==2.13.0
	$(BIN)/pip install -q -e ".[dev]"
	touch $(STAMP)

venv install: system-deps $(STAMP)

test: install
	$(BIN)/python -m pytest -q

test-fast: install
	$(BIN)/python -m pytest -q -m "not slow"

demo: install
	$(BIN)/synagent data synth --out runs/demo/data --seed 0 --overwrite
	$(BIN)/synagent data info runs/demo/data
	$(BIN)/synagent data check runs/demo/data
	$(BIN)/synagent play --dataset runs/demo/data --pick pair --every 2 --out runs/demo/pair_carry.mp4
	@# Stage I in small: carry excerpts on the agent's own body, a short solo + duo run
	rm -rf runs/demo/tiny_full runs/demo/tiny_carry runs/demo/stage1
	$(BIN)/synagent data synth --out runs/demo/tiny_full --subjects agent \
	    --objects woodchair suitcase monitor --solo-per-subject 3 --pairs 0 --seed 0
	$(BIN)/synagent data excerpt runs/demo/tiny_full --out runs/demo/tiny_carry --seconds 2 --lead -1.5
	$(BIN)/synagent stage1 --dataset runs/demo/tiny_carry --torch-threads 1 \
	    --config zoo_configs/stage1_tiny.yml --out runs/demo/stage1 --steps 60000 20000
	$(BIN)/synagent eval imitation --model runs/demo/stage1/all/duo \
	    --intermimic runs/demo/stage1/all/solo --video agent_suitcase_002 \
	    --out runs/demo/stage1/eval/imitation

clean:
	rm -rf $(VENV) runs .pytest_cache
