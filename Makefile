# Quick start: `make demo` and `make test` on a fresh machine (Python >= 3.11, pip, gcc).
PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python
STAMP   = $(VENV)/.installed

.PHONY: venv test typecheck demo bench examples reproduce calibrate clean mutation mutation-smoke coverage docs docs-clean test-base dist check-dist

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[test,codegen,fmu,distributed,control,learn]"
	touch $(STAMP)

MUTSTAMP = $(VENV)/.mutation-installed
$(MUTSTAMP): $(STAMP)
	$(PY) -m pip install -q -e ".[mutation]"
	touch $(MUTSTAMP)

venv: $(STAMP)

test: $(STAMP)
	MPLBACKEND=Agg $(PY) -m pytest

typecheck: $(STAMP)
	$(PY) -m mypy

demo: $(STAMP)
	MPLBACKEND=Agg $(PY) examples/demo.py out/demo

examples: $(STAMP)
	for f in examples/*.py; do MPLBACKEND=Agg $(PY) $$f || exit 1; done

reproduce: $(STAMP)
	MPLBACKEND=Agg $(PY) -m stages.cli reproduce --out out/reproduce

calibrate: $(STAMP)
	MPLBACKEND=Agg $(PY) -m stages.cli calibrate --out out/calibrated.json

bench: $(STAMP)
	MPLBACKEND=Agg $(PY) benchmarks/run_all.py

# mutation testing (slow: hours for every physics module; see docs/testing.md)
mutation: $(MUTSTAMP)
	MPLBACKEND=Agg $(PY) tools/mutation.py --min-score 0.9

# the CI-sized subset (about a minute)
mutation-smoke: $(MUTSTAMP)
	MPLBACKEND=Agg $(PY) tools/mutation.py --preset smoke --min-score 0.9

# branch coverage of bondgraph and stages, uncovered branches listed; HTML report in out/coverage
# (two xdist workers: the 2 cores of the reference box; COV_WORKERS=0 runs in one process).
# Child processes (the CLI and runtime tests start python -m ...) are measured too: the
# [tool.coverage.run] section of pyproject.toml (patch = subprocess, parallel data files in out/,
# combined by pytest-cov at the end); the per-package figures: tools/coverage_summary.py
COV_WORKERS ?= 2
coverage: $(MUTSTAMP)
	rm -f out/.coverage out/.coverage.*
	MPLBACKEND=Agg $(PY) -m pytest -n $(COV_WORKERS) -p no:randomly --cov=bondgraph --cov=stages --cov-branch \
		--cov-report=term-missing:skip-covered --cov-report=html:out/coverage \
		--cov-report=json:out/coverage.json; status=$$?; \
		$(PY) tools/coverage_summary.py out/coverage.json; exit $$status


# the documentation site (Sphinx + numpydoc + sphinx-gallery): warnings are errors, the gallery
# runs, every internal link and cross-reference must resolve; output in docs/_build/html
DOCS_STAMP = $(VENV)/.docs-installed
$(DOCS_STAMP): $(STAMP)
	$(PY) -m pip install -q -e ".[docs]"
	touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)
	MPLBACKEND=Agg $(PY) -m sphinx -W --keep-going -q -b html docs docs/_build/html
	@echo "docs: docs/_build/html/index.html"

# the suite with only the base dependencies (+ pytest): tests of optional extras must skip
BASE_VENV ?= .venv-base
BASE_PY    = $(BASE_VENV)/bin/python
$(BASE_VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(BASE_VENV)
	$(BASE_PY) -m pip install -q --upgrade pip
	$(BASE_PY) -m pip install -q -e . pytest
	touch $(BASE_VENV)/.installed

test-base: $(BASE_VENV)/.installed
	MPLBACKEND=Agg $(BASE_PY) -m pytest -p no:cacheprovider

# an sdist and a wheel in dist/; check-dist installs the wheel in a clean venv (no source tree
# on the path) and runs the quick start, the CLI and a calibrated-set load from the wheel
dist: $(STAMP)
	rm -rf dist
	$(PY) -m pip install -q build
	$(PY) -m build -q --outdir dist . > /dev/null

check-dist: dist
	rm -rf build/wheel-venv
	$(PYTHON) -m venv build/wheel-venv
	build/wheel-venv/bin/python -m pip install -q dist/*.whl
	cd build && MPLBACKEND=Agg wheel-venv/bin/python ../.ci/wheel_smoke.py
	build/wheel-venv/bin/stage-twin --version

docs-clean:
	rm -rf docs/_build docs/auto_examples docs/generated docs/sg_execution_times.rst

clean: docs-clean
	rm -rf $(VENV) $(BASE_VENV) build dist *.egg-info out
