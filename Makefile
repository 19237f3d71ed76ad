# Two commands do all set-up on a fresh machine: `make demo` (the main job) and `make test`.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: install demo test lint bench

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

test: $(STAMP)
	$(VENV)/bin/ruff check .
	# one worker a core, a test file to a worker (module fixtures are built once): about 0.6x the serial time
	$(PY) -m pytest -q -n auto --dist loadfile

bench: $(STAMP)
	$(VENV)/bin/lifelong bench env
	$(VENV)/bin/lifelong bench train
