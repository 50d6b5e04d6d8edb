# Each target (re)creates the local virtual environment from pyproject.toml, then runs.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: venv demo test bench bench-rl clean

$(STAMP): pyproject.toml setup.py hpam_robot/actuation/hpam_muscle.c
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

bench: $(STAMP)
	$(BIN)/python -m pytest -q -m slow
	for f in benchmarks/bench_*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

# the trainings of issue 12 (long: 30 min each on 2 cores): installs the optional extra `rl`
# (stable-baselines3 + the CPU build of torch, ~200 MB download, ~870 MB installed), then writes
# one run directory each under runs/ (policy, curve, evaluation table, recording)
bench-rl: $(STAMP)
	$(BIN)/python -m pip install -q -e '.[rl]'
	$(BIN)/python benchmarks/bench_randomization.py
	$(BIN)/python examples/train_worm.py --minutes 30 --out runs/bench-worm --overwrite
	$(BIN)/python examples/train_worm.py --minutes 30 --randomize --out runs/bench-worm-dr --overwrite
	$(BIN)/python examples/train_arm.py --minutes 30 --out runs/bench-arm --overwrite

clean:
	rm -rf $(VENV) .pytest_cache
