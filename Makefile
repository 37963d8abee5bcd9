# dronemule: make setup | demo | test | bench | lock
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
# the runtime stack (requirements/run.lock) and the project: enough for `make demo`
RUN_STAMP := $(VENV)/.installed-run
# everything (requirements/test.lock), the numba warm-up and the browser: `make setup`/`test`
STAMP := $(VENV)/.installed
# every requirement pinned with its hashes; the project itself is built with the locked
# setuptools (no build isolation, so nothing unhashed is downloaded)
PIP_LOCKED := $(BIN)/python -m pip install -q --require-hashes -r
PIP_PROJECT := $(BIN)/python -m pip install -q --no-deps --no-build-isolation -e .

.PHONY: setup demo test bench lock clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(RUN_STAMP): pyproject.toml requirements/run.lock | $(BIN)/python
	$(PIP_LOCKED) requirements/run.lock
	$(PIP_PROJECT)
	touch $(RUN_STAMP)

$(STAMP): pyproject.toml requirements/test.lock | $(BIN)/python
	$(PIP_LOCKED) requirements/test.lock
	$(PIP_PROJECT)
	$(BIN)/python -m dronemule.warmup
	bash scripts/install-browser.sh
	touch $(STAMP) $(RUN_STAMP)

setup: $(STAMP)

# only the runtime lock (no pytest, selenium or browser); the first plan compiles the kernels
demo: $(RUN_STAMP)
	$(BIN)/dronemule demo --output out/demo

# lint, types and the package layers first (seconds), then the tests
test: $(STAMP)
	$(BIN)/ruff check src
	$(BIN)/mypy
	if [ -f ../shared/tools/import_cycles.py ]; then \
		$(BIN)/python ../shared/tools/import_cycles.py src/dronemule; fi
	$(BIN)/python -m pytest tests

bench: $(STAMP)
	$(BIN)/python benchmarks/run.py

# Regenerate requirements/*.lock (pinned versions with their sha256 hashes) with uv. Run it
# after changing [project] dependencies or optional-dependencies in pyproject.toml, or
# requirements/build.in, and commit the locks. The versions already locked are kept (figures
# and the deterministic OR-Tools order depend on them); to move on deliberately:
#   make lock UPGRADE=--upgrade                    (everything)
#   make lock UPGRADE='--upgrade-package numpy'    (one package)
# run.lock is constrained by test.lock, so both lock the same version of every package.
UPGRADE ?=
LOCK_FLAGS := --quiet --universal --generate-hashes --custom-compile-command 'make lock'
lock: | $(BIN)/python
	$(BIN)/python -m uv --version >/dev/null 2>&1 || $(BIN)/python -m pip install -q uv
	$(BIN)/python -m uv pip compile $(LOCK_FLAGS) $(UPGRADE) pyproject.toml requirements/build.in \
	    --extra test --extra dask -o requirements/test.lock
	$(BIN)/python -m uv pip compile $(LOCK_FLAGS) pyproject.toml requirements/build.in \
	    -c requirements/test.lock -o requirements/run.lock

clean:
	rm -rf out build src/*.egg-info
