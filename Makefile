# Quick start: `make demo` and `make test` on a fresh machine (Python >= 3.11, pip, gcc).
PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python
STAMP   = $(VENV)/.installed

.PHONY: venv test typecheck demo bench examples reproduce calibrate clean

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
	MPLBACKEND=Agg $(PY) examples/demo.py out/demo

examples: $(STAMP)
	for f in examples/*.py; do MPLBACKEND=Agg $(PY) $$f || exit 1; done

reproduce: $(STAMP)
	MPLBACKEND=Agg $(PY) -m stages.cli reproduce --out out/reproduce

calibrate: $(STAMP)
	MPLBACKEND=Agg $(PY) -m stages.cli calibrate --out stages/calibrated.json

bench: $(STAMP)
	MPLBACKEND=Agg $(PY) benchmarks/run_all.py

clean:
	rm -rf $(VENV) build *.egg-info out
