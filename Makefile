# Each target (re)creates the local virtual environment from pyproject.toml, then runs.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: venv demo test bench clean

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

clean:
	rm -rf $(VENV) .pytest_cache
