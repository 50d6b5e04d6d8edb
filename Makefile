# Each target (re)creates the local virtual environment from pyproject.toml, then runs.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: venv demo test lint bench bench-rl clean

$(STAMP): pyproject.toml setup.py hpam_robot/actuation/hpam_muscle.c hpam_robot/actuation/hpam_layout.h
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[dev]'
	touch $(STAMP)

venv: $(STAMP)

# the main job on built-in defaults: one muscle's equilibrium, then the worm crawling for 10 s,
# with a Rerun recording of the run (open it with: .venv/bin/hpam replay out/worm.rrd)
demo: $(STAMP)
	$(BIN)/hpam solve --preset table1-a60 --p-kpa 50
	$(BIN)/python examples/worm_gait.py --rrd out/worm.rrd

test: $(STAMP)
	$(BIN)/python -m pytest -q

# ruff at the version pinned in the dev extra, with the rules listed in pyproject.toml
lint: $(STAMP)
	$(BIN)/ruff check .

bench: $(STAMP)
	$(BIN)/python -m pytest -q -m slow
	for f in benchmarks/bench_*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

# the trainings of issue 12: installs the optional extra `rl` (stable-baselines3 + the CPU build
# of torch, ~200 MB download, ~870 MB installed), then trains two at a time, one per core (30 min
# of wall time each), writing one run directory each under runs/ (policy, curve, evaluation
# table, recording), and prints their tables (benchmarks/rl_tables.py). Worm: PPO on Worm-v1 at
# dt 2e-4 s with a 1 s sin/cos clock and gSDE, evaluated on Worm-v0's defaults (randomised: the
# valve range 0.04..0.07 s in training, the stability guard refuses 0.035 s at 2e-4 s). Arm: PPO
# with incremental actions on Arm-v0.
WORM_RL := --minutes 30 --threads 1 --env hpam/Worm-v0 --train-env hpam/Worm-v1 --train-timestep 2e-4 --clock 1.0 \
	--sde --log-std-init -1
ARM_RL := --env hpam/Arm-v0 --minutes 30 --threads 1 --incremental 0.1 --log-std-init -0.5
bench-rl: $(STAMP)
	$(BIN)/python -m pip install -q torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu
	$(BIN)/python -m pip install -q -e '.[rl]'
	$(BIN)/python benchmarks/bench_randomization.py
	mkdir -p runs
	taskset -c 0 $(BIN)/python examples/train_worm.py $(WORM_RL) \
	    --out runs/bench-worm --overwrite > runs/bench-worm.log 2>&1 & w=$$!; \
	taskset -c 1 $(BIN)/python examples/train_arm.py $(ARM_RL) \
	    --out runs/bench-arm --overwrite > runs/bench-arm.log 2>&1 & a=$$!; \
	wait $$w && wait $$a
	$(BIN)/python examples/train_worm.py $(WORM_RL) --randomize --train-valve-tau 0.04 0.07 \
	    --cem-generations 0 \
	    --out runs/bench-worm-dr --overwrite
	$(BIN)/python benchmarks/rl_tables.py runs/bench-worm runs/bench-worm-dr runs/bench-arm

clean:
	rm -rf $(VENV) .pytest_cache
