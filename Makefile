# Two entry points, each of which creates or updates the virtual environment it needs:
#   make up     the simulated swarm (swarm up)
#   make test   lint, type-check and the whole test suite
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: up test lint venv clean

$(STAMP): pyproject.toml
	@test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

venv: $(STAMP)

up: $(STAMP)
	$(VENV)/bin/swarm up $(ARGS)

lint: $(STAMP)
	$(VENV)/bin/ruff check swarm robot navigator observer tests bench
	$(VENV)/bin/mypy

test: lint
	$(VENV)/bin/pytest -q $(ARGS)

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
