# Two commands do everything on a fresh machine:
#   make run    set up, build the sample project if missing, open the workbench on it
#   make test   set up, run the whole test suite offscreen
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
SAMPLE ?= sample_project

.PHONY: run test bench setup system-deps lint clean

run: setup $(SAMPLE)/project.json
	$(PY) -m workbench gui $(SAMPLE)

# the sample with a model trained on its hand-annotated frames and the synthesis codebook
$(SAMPLE)/project.json:
	$(PY) -m workbench sample $(SAMPLE).partial
	$(PY) -m workbench train $(SAMPLE).partial -o $(SAMPLE).partial/model.npz -q
	$(PY) -m workbench codebook $(SAMPLE).partial -q > /dev/null
	mv $(SAMPLE).partial $(SAMPLE)

test: setup
	@bash scripts/system_deps.sh --test
	QT_QPA_PLATFORM=offscreen $(PY) -m pytest -q
	$(VENV)/bin/lint-imports

bench: setup
	$(PY) -m bench

setup: system-deps $(STAMP)

system-deps:
	@bash scripts/system_deps.sh

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	@touch $(STAMP)

lint: setup
	$(VENV)/bin/lint-imports

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
