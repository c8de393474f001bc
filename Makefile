# quadtrav developer commands. Each target sets up the virtual environment from the
# lock file first if it is missing or the lock changed, and does nothing more when it is there.
VENV ?= .venv
PYTHON := $(VENV)/bin/python
STAMP := $(VENV)/.installed-from-lock
PIP_VERSION := 25.3
export PATH := $(abspath $(VENV))/bin:$(PATH)

.PHONY: setup repro test test-fast lint regression regression-update bench params lock ui \
	render-deps envelope clean-venv

setup: $(STAMP)

$(STAMP): requirements.lock pyproject.toml
	@test -x $(PYTHON) || python3 -m venv $(VENV)
	$(PYTHON) -m pip install --quiet --disable-pip-version-check pip==$(PIP_VERSION)
	$(PYTHON) -m pip install --quiet --disable-pip-version-check -r requirements.lock
	$(PYTHON) -m pip install --quiet --disable-pip-version-check --no-deps -e .
	$(PYTHON) -m pip check
	@ldconfig -p | grep -q 'libEGL.so.1' || $(MAKE) render-deps || \
		echo "note: no EGL libraries and could not install them; render-trial will say so"
	@touch $@

repro: $(STAMP)  ## run the pipeline (dvc repro) from the committed params.yaml
	dvc repro

# Test files side by side: pytest-xdist workers (auto: one per core), each file on one worker,
# in collection order (tests/conftest.py puts the files declaring the longest time-out first)
TEST_WORKERS ?= auto
SIDE_BY_SIDE := -n $(TEST_WORKERS) --dist loadfile --no-loadscope-reorder
test: $(STAMP)  ## all tests, the slow end-to-end ones included; test files side by side
	$(PYTHON) -m pytest $(SIDE_BY_SIDE)

test-fast: $(STAMP)  ## the tests without the slow end-to-end ones
	$(PYTHON) -m pytest -m "not slow" $(SIDE_BY_SIDE)

lint: $(STAMP)
	$(PYTHON) -m ruff check src tests benchmarks

regression: $(STAMP)  ## the pipeline on conf/profile/ci.yaml in build/regression, checked against .ci/
	$(PYTHON) -m quadtrav.regression run

regression-update: $(STAMP)  ## the same, then rewrite .ci/reference_metrics.json (on purpose; commit why)
	$(PYTHON) -m quadtrav.regression run --update

bench: $(STAMP)  ## speed benchmarks, printed as ratios against in-run references
	$(PYTHON) benchmarks/bench_terrain.py
	$(PYTHON) benchmarks/bench_rollouts.py
	$(PYTHON) benchmarks/bench_train.py
	$(PYTHON) benchmarks/bench_dwa.py
	$(PYTHON) benchmarks/bench_traversability_map.py

envelope: $(STAMP)  ## the robot's capability envelope -> reports/robot/envelope.{json,png}
	$(PYTHON) benchmarks/robot_envelope.py

render-deps:  ## Debian packages for offscreen rendering (quadtrav render-trial): EGL and OSMesa
	apt-get update -qq && apt-get install -y -qq libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6

params: $(STAMP)  ## recompose params.yaml from conf/ after editing conf/
	$(VENV)/bin/quadtrav params

ui: $(STAMP)  ## the MLflow UI on this project's store, opened on the pipeline's runs
	$(VENV)/bin/quadtrav ui --port 5000

lock:  ## re-resolve pyproject.toml's dependencies into requirements.lock (exact pins)
	rm -rf .lock-venv && python3 -m venv .lock-venv
	.lock-venv/bin/pip install --quiet --disable-pip-version-check pip==$(PIP_VERSION)
	.lock-venv/bin/pip install --quiet --disable-pip-version-check -e '.[dev]'
	.lock-venv/bin/pip freeze --exclude-editable > requirements.lock
	rm -rf .lock-venv

clean-venv:
	rm -rf $(VENV)
