# make demo / make test bootstrap .venv on a fresh machine (Python 3.12, editable install
# with the dev and cluster extras), reinstalling only when pyproject.toml changed.
SHELL := /bin/bash
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: venv test test-slow demo lint bench clean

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
	  echo "error: Python 3.12 is required (lerobot 0.7 needs it): put python3.12 on PATH or 'pyenv install 3.12'" >&2; \
	  exit 1; \
	fi; \
	echo "creating $(VENV) with $$py"; \
	"$$py" -m venv $(VENV)

# A fresh install downloads lerobot, torch and mujoco (lerobot 0.7.1: 7.5 GB in the venv; pip
# took 258 s on the dev machine, 2 shared cores, some wheels in its pip cache): say so first, then print one numbered line per package pip collects and, while pip
# installs them without a word, the seconds elapsed every 20 s (the full log is kept).
$(STAMP): pyproject.toml | $(PY)
	@echo "installing this package with pip install -e '.[dev,cluster]' into $(VENV): on a fresh machine"
	@echo "lerobot, torch and mujoco download and install (about 7.5 GB, a few minutes); progress below,"
	@echo "full log in $(VENV)/pip-install.log"
	@$(PY) -m pip install --quiet --upgrade pip
	@# mujoco-core 4 installed over a monolithic mujoco 3 leaves 3.x plugins that fail to load
	@if $(PY) -m pip show mujoco 2>/dev/null | grep -q '^Version: 3\.'; then \
	  echo "removing mujoco 3 and so101-nexus first (mujoco-core 4 and the vendored model replace them)"; \
	  $(PY) -m pip uninstall --quiet -y mujoco so101-nexus; fi
	@set -o pipefail; start=$$SECONDS; \
	( while sleep 20; do echo "  ... $$((SECONDS - start)) s"; done ) & beat=$$!; \
	$(PY) -m pip install -e '.[dev,cluster]' 2>&1 | tee $(VENV)/pip-install.log \
	  | awk '/^(Collecting|Downloading|Installing collected|Successfully installed)/ \
	         { n++; printf "  [%3d] %s\n", n, substr($$0, 1, 100); fflush() }'; \
	status=$$?; kill $$beat 2>/dev/null; \
	if [ $$status -ne 0 ]; then echo "pip install failed; the end of $(VENV)/pip-install.log:" >&2; \
	  tail -n 30 $(VENV)/pip-install.log >&2; exit 1; fi; \
	echo "  pip took $$((SECONDS - start)) s"
	@touch $(STAMP)
	@echo "installed: $(VENV) is ready"

# Two tiers (README, "Tests"): `make test` every test not marked slow, on TEST_WORKERS pytest-xdist
# workers (a test file stays on one worker: its module fixtures are built once); `make
# test-slow` the tests marked @pytest.mark.slow (Monte-Carlo studies, long sweeps, the
# walk-through's training, real Ray clusters), one at a time. A tier that selects no test
# fails (pytest's exit status 5).
TEST_WORKERS ?= 2

test: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m pytest -q -m "not slow" -n $(TEST_WORKERS) --dist loadfile

test-slow: $(STAMP)
	$(PY) -m pytest -q -m slow

demo: $(STAMP)
	$(VENV)/bin/dsgrasp-demo

lint: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .

bench: $(STAMP)
	$(PY) benchmarks/run.py

clean:
	rm -rf $(VENV)
