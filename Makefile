# dronemule: make setup | demo | test | bench | constraints
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test bench constraints clean

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[test]'
	$(BIN)/python -m dronemule.warmup
	bash scripts/install-browser.sh
	touch $(STAMP)

setup: $(STAMP)

demo: $(STAMP)
	$(BIN)/dronemule demo --output out/demo

test: $(STAMP)
	$(BIN)/python -m pytest tests

bench: $(STAMP)
	$(BIN)/python benchmarks/run.py

# after a deliberate upgrade inside .venv: pin the venv's versions again (commit the file)
constraints: $(STAMP)
	$(BIN)/python scripts/constraints.py

clean:
	rm -rf out build src/*.egg-info
