# Set-up and run targets. `make test` and `make demo` each create the environment first.
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= egl

.PHONY: venv install test test-fast demo bench bench-gpu check clean system-deps

system-deps:
	@# Headless rendering (software EGL) and the PostgreSQL server the sweep test starts;
	@# needs root, skipped quietly otherwise.
	@if command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = "0" ]; then \
	  dpkg -s libegl1 libegl-mesa0 libgl1 postgresql >/dev/null 2>&1 || \
	  (apt-get update -qq && apt-get install -y -qq libegl1 libegl-mesa0 libgl1 postgresql >/dev/null); \
	fi

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

$(STAMP): $(BIN)/python setup.cfg pyproject.toml
	@# torch pinned here: a local CPU build; an unpinned torch pulls a multi-GB CUDA build.
	$(BIN)/pip install -q torch==2.13.0
	@# gpu: MuJoCo Warp (its tests run on Warp's CPU device)
	$(BIN)/pip install -q -e ".[dev,gpu]"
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
	@# The shipped tiny Stage I duo model on the clips it was trained on: two agents carry to the end
	$(BIN)/synagent data synth --out runs/demo/tiny_full --subjects agent \
	    --objects woodchair suitcase monitor --solo-per-subject 3 --pairs 0 --seed 0 --overwrite
	$(BIN)/synagent data excerpt runs/demo/tiny_full --out runs/demo/tiny_carry --seconds 2 \
	    --lead -1.5 --overwrite
	$(BIN)/synagent eval imitation --model pretrained:stage1-tiny --dataset runs/demo/tiny_carry \
	    --video agent_suitcase_002 --out runs/demo/pretrained/imitation
	@# Stage I in small: a short solo + duo run (it learns, but cannot learn the carry this fast)
	$(BIN)/synagent stage1 --dataset runs/demo/tiny_carry --torch-threads 1 --overwrite \
	    --config zoo_configs/stage1_tiny.yml --out runs/demo/stage1 --steps 60000 20000
	$(BIN)/synagent eval imitation --model runs/demo/stage1/all/duo \
	    --intermimic runs/demo/stage1/all/solo --video agent_suitcase_002 \
	    --out runs/demo/stage1/eval/imitation
	@# The shipped tiny Stage III student: no reference motion, only where the box must go
	$(BIN)/synagent data synth --out runs/demo/pairs_people --solo-per-subject 0 --pairs 6 \
	    --seed 2 --overwrite
	$(BIN)/synagent retarget runs/demo/pairs_people --out runs/demo/pairs_agent --pair \
	    --hands none --workers 2 --overwrite --clips pair_subj_longarm_subj_narrow_box_long_002 \
	    pair_subj_stocky_subj_tall_box_large_004
	$(BIN)/synagent data excerpt runs/demo/pairs_agent --out runs/demo/tiny_pairs --seconds 2 \
	    --lead -1.5 --subsets pair_box --overwrite
	$(BIN)/synagent play --dataset runs/demo/tiny_pairs --object box_long \
	    --model pretrained:stage3-tiny --every 2 --out runs/demo/stage3/own_path.mp4
	@# The shipped steering student, told only a path of the user's: 0.8 m along the pair's
	@# heading (45 degrees on the world's ground plane), from rest, from the start it knows
	$(BIN)/synagent data synth --out runs/demo/branch_people --solo-per-subject 0 --pairs 6 \
	    --seed 2 --branches 0 --branch-speeds 0.6 --overwrite
	$(BIN)/synagent retarget runs/demo/branch_people --out runs/demo/branch_agent --pair \
	    --hands none --workers 1 --overwrite \
	    --clips pair_subj_longarm_subj_narrow_box_long_002_turn+000_v060
	$(BIN)/synagent data excerpt runs/demo/branch_agent --out runs/demo/branch_start \
	    --seconds 2.5 --lead -1.8 --overwrite
	$(BIN)/synagent play --dataset runs/demo/branch_start --object box_long \
	    --model pretrained:stage3-tiny-steering --path from:line:0.566,0.566 --speed 0.7 \
	    --accel 0.27 --hold 0 --every 2 --out runs/demo/stage3/commanded_line.mp4
	@# The steering student of 'synagent steering', from a start of a seed it never saw, along a
	@# path with a turn chosen before its result was seen (docs/results/log/steering.md)
	$(BIN)/synagent data synth --out runs/demo/steer_people --solo-per-subject 0 --pairs 1 \
	    --seed 4242 --pair-objects box_long --routes 3,0,1,0,1 --branch-speeds 0.6 --overwrite
	$(BIN)/synagent retarget runs/demo/steer_people --out runs/demo/steer_agent --pair \
	    --hands none --grip-depth 0.07 --sole-floor --scale-heights --workers 1 --overwrite
	$(BIN)/synagent data excerpt runs/demo/steer_agent --out runs/demo/steer_start --seconds 2.5 \
	    --lead -1.8 --overwrite
	$(BIN)/synagent play --dataset runs/demo/steer_start --model pretrained:stage3-steering \
	    --path ahead:route:1,45,1.5,0.5 --speed 0.6 --accel 0.27 --hold 1 --every 2 \
	    --out runs/demo/stage3/steering_turn.mp4
	@echo "shipped Stage I model's carry: runs/demo/pretrained/imitation_agent_suitcase_002.mp4"
	@echo "shipped Stage III model along the box's path: runs/demo/stage3/own_path.mp4 (.png)"
	@echo "shipped steering model along a commanded line: runs/demo/stage3/commanded_line.mp4 (.png)"
	@echo "steering student along a path with a turn: runs/demo/stage3/steering_turn.mp4 (.png)"

# On a GPU machine: the warp backend's equality tests on the GPU, then its throughput (<10 min)
bench-gpu: install
	SB3_SYNAGENT_WARP_DEVICE=cuda $(BIN)/python -m pytest -q tests/sim/test_warp_batch.py \
	    tests/envs/test_warp_scenes.py tests/wrappers/test_warp_vec.py \
	    tests/training/test_warp_training.py
	$(BIN)/python benchmarks/gpu_throughput.py --device cuda --seconds 60

bench: install
	$(BIN)/python benchmarks/env_throughput.py
	$(BIN)/python benchmarks/training_throughput.py
	$(BIN)/python benchmarks/physics_settings.py
	$(BIN)/python benchmarks/humanoid_stability.py

check: install
	$(BIN)/ruff check sb3_synagent wrappers callbacks tests benchmarks examples
	$(BIN)/ruff format --check sb3_synagent wrappers callbacks tests benchmarks examples
	$(BIN)/mypy

clean:
	rm -rf $(VENV) runs .pytest_cache
