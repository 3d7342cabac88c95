# make demo / make test bootstrap .venv on a fresh machine (Python 3.12, editable install
# with the dev and cluster extras), reinstalling only when pyproject.toml changed.
SHELL := /bin/bash
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: venv test demo lint bench clean

venv: $(STAMP)

$(PY):
	@py=$$(command -v python3.12 2>/dev/null); \
	if [ -z "$$py" ] || ! "$$py" -c 'import sys; assert sys.version_info[:2] == (3, 12)' 2>/dev/null; then \
	  py=""; \
	  if command -v pyenv >/dev/null 2>&1; then \
	    v=$$(pyenv versions --bare 2>/dev/null | grep -E '^3\.12(\.[0-9]+)?$$' | sort -V | tail -n 1); \
	    [ -n "$$v" ] && py="$$(pyenv root)/versions/$$v/bin/python3.12"; \
	  fi; \
	fi; \
	if [ -z "$$py" ] || [ ! -x "$$py" ]; then \
	  echo "error: Python 3.12 is required (lerobot 0.6 needs it): put python3.12 on PATH or 'pyenv install 3.12'" >&2; \
	  exit 1; \
	fi; \
	echo "creating $(VENV) with $$py"; \
	"$$py" -m venv $(VENV)

$(STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev,cluster]'
	@touch $(STAMP)

test: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m pytest -q

demo: $(STAMP)
	$(VENV)/bin/dsgrasp-demo

lint: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .

bench: $(STAMP)
	$(PY) benchmarks/run.py

clean:
	rm -rf $(VENV)
