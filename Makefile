# Two commands do everything on a fresh machine:
#   make run    set up, build the sample project if missing, open the workbench on it
#   make test   set up, run the whole test suite offscreen
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
KERNELS := $(VENV)/.kernels-stamp
SAMPLE ?= sample_project
MENPOFIT_VENV := .venv-menpofit
MENPOFIT_STAMP := $(MENPOFIT_VENV)/.installed-stamp

.PHONY: run test bench setup system-deps lint clean

run: setup $(SAMPLE)/project.json $(SAMPLE)/.grid-s1-imported
	$(PY) -m workbench gui $(SAMPLE) --media bbaf3s

# the sample with a model trained on its hand-annotated frames and the synthesis codebook
$(SAMPLE)/project.json:
	$(PY) -m workbench sample $(SAMPLE).partial
	$(PY) -m workbench train $(SAMPLE).partial -o $(SAMPLE).partial/model.npz -q
	$(PY) -m workbench codebook $(SAMPLE).partial -q > /dev/null
	mv $(SAMPLE).partial $(SAMPLE)

# a real talker beside the synthetic one: 30 GRID s1 sentences (CC BY 4.0, sample_data/grid-s1)
$(SAMPLE)/.grid-s1-imported: | $(SAMPLE)/project.json
	$(PY) -m workbench import $(SAMPLE) sample_data/grid-s1 --talker s1 -q
	@touch $@

test: setup
	@bash scripts/system_deps.sh --test
	QT_QPA_PLATFORM=offscreen $(PY) -m pytest -q
	$(VENV)/bin/lint-imports

bench: setup $(MENPOFIT_STAMP)
	$(PY) -m bench

# menpofit, the baseline of bench/bench_fit.py, in its own venv (it needs scipy<1.14, numpy<2);
# if it cannot be installed the benchmark says so and goes on without it
$(MENPOFIT_STAMP):
	-@test -x $(MENPOFIT_VENV)/bin/python || $(PYTHON) -m venv $(MENPOFIT_VENV)
	-$(MENPOFIT_VENV)/bin/pip install -q menpofit==0.7.1 "scipy<1.14" "numpy<2" && touch $@

setup: system-deps $(STAMP) $(KERNELS)

system-deps:
	@bash scripts/system_deps.sh

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test,proposals]'
	@touch $(STAMP)

# the fitter's compiled kernels, cached on disk so that no first fit waits for Numba
$(KERNELS): $(STAMP) core/fitting/kernels.py
	$(PY) -m core.fitting.warm
	@touch $@

lint: setup
	$(VENV)/bin/lint-imports

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
