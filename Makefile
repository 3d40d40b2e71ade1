# Quick start: `make demo` and `make test` on a fresh machine (Python >= 3.11, pip, gcc).
PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python
STAMP   = $(VENV)/.installed

.PHONY: venv test typecheck demo bench examples reproduce calibrate clean docs docs-clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[test,codegen,fmu,distributed,control]"
	touch $(STAMP)

venv: $(STAMP)

test: $(STAMP)
	MPLBACKEND=Agg $(PY) -m pytest

typecheck: $(STAMP)
	$(PY) -m mypy

demo: $(STAMP)
	MPLBACKEND=Agg $(PY) examples/demo.py

examples: $(STAMP)
	for f in examples/*.py; do MPLBACKEND=Agg $(PY) $$f || exit 1; done

reproduce: $(STAMP)
	MPLBACKEND=Agg $(PY) -m stages.cli reproduce --out out/reproduce

calibrate: $(STAMP)
	MPLBACKEND=Agg $(PY) -m stages.cli calibrate --out stages/calibrated.json

bench: $(STAMP)
	MPLBACKEND=Agg $(PY) benchmarks/run_all.py

# the documentation site (Sphinx + numpydoc + sphinx-gallery): warnings are errors, the gallery
# runs, every internal link and cross-reference must resolve; output in docs/_build/html
DOCS_STAMP = $(VENV)/.docs-installed
$(DOCS_STAMP): $(STAMP)
	$(PY) -m pip install -q -e ".[docs]"
	touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)
	MPLBACKEND=Agg $(PY) -m sphinx -W --keep-going -q -b html docs docs/_build/html
	@echo "docs: docs/_build/html/index.html"

docs-clean:
	rm -rf docs/_build docs/auto_examples docs/generated docs/sg_execution_times.rst

clean: docs-clean
	rm -rf $(VENV) build *.egg-info out
