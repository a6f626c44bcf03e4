# Two entry points, each of which creates or updates the virtual environment it needs:
#   make up     the simulated swarm (swarm up)
#   make test   lint, type-check and the whole test suite
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: up test lint venv clean browser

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
	$(VENV)/bin/lint-imports --no-cache

# Debian's chromium for the browser test (installed where we may; the test says so if it is missing)
browser:
	@command -v chromium >/dev/null 2>&1 || { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1 && \
		(apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null) \
		|| echo "chromium not installed: the browser test will be skipped"; }

test: lint browser
	$(VENV)/bin/pytest -q $(ARGS)

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
