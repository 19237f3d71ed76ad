# Two commands do all set-up on a fresh machine: `make demo` (the main job) and `make test`.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: install demo warm test test-fast lint bench

$(STAMP): pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	# CPU torch first: an unpinned torch with none installed would pull a multi-GB CUDA build.
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e '.[dev,ray,postgres]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/lifelong demo

# Hypothesis draws from a seed printed first, so that a failure reproduces: HYPOTHESIS_SEED=N make test
HYPOTHESIS_SEED ?= $(shell date +%s)

# numba's kernels compiled into their cache once, by one process a robot, before the test workers start
# (otherwise the workers and the CLI's subprocesses each compile them again): tests/warm_kernels.py
warm: $(STAMP)
	$(PY) -m tests.warm_kernels epuck & pid=$$!; $(PY) -m tests.warm_kernels burger; status=$$?; wait $$pid && exit $$status

test: $(STAMP) warm
	$(VENV)/bin/ruff check .
	@echo "hypothesis seed $(HYPOTHESIS_SEED) (rerun with HYPOTHESIS_SEED=$(HYPOTHESIS_SEED) make test)"
	# one worker a core, a test file to a worker (module fixtures are built once): about 0.6x the serial time;
	# files in collection order, which tests/conftest.py makes longest first (xdist would sort by test count)
	$(PY) -m pytest -q -n auto --dist loadfile --no-loadscope-reorder --hypothesis-seed=$(HYPOTHESIS_SEED)

# the fast lane for a developer's loop: everything but fuzzing, signals, Ray, wheels, the README and studies
test-fast: $(STAMP)
	$(VENV)/bin/ruff check .
	$(PY) -m pytest -q -n auto --dist load -m "not slow"

bench: $(STAMP)
	$(VENV)/bin/lifelong bench env
	$(VENV)/bin/lifelong bench train
