# Quick start: `make demo` and `make test` on a fresh machine (Python >= 3.11, pip, gcc).
PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python
STAMP   = $(VENV)/.installed

.PHONY: venv test typecheck demo bench examples reproduce calibrate clean mutation mutation-smoke coverage

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[test,codegen,fmu,distributed,control]"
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
	MPLBACKEND=Agg $(PY) examples/demo.py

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
coverage: $(MUTSTAMP)
	MPLBACKEND=Agg $(PY) -m pytest --cov=bondgraph --cov=stages --cov-branch \
		--cov-report=term-missing:skip-covered --cov-report=html:out/coverage

clean:
	rm -rf $(VENV) build *.egg-info out
