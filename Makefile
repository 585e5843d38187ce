# knotlab: `make run` serves the dashboard, `make test` runs every test.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: run test lint bench notebooks report clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

run: $(STAMP)
	$(PY) -m dashboard.serve --port 5006   # panel serve dashboard/app.py, flags in dashboard/serve.py

test: $(STAMP)
	$(PY) -m ruff check knotlab dashboard tests bench
	$(PY) -m pytest

lint: $(STAMP)
	$(PY) -m ruff check knotlab dashboard tests bench

bench: $(STAMP)
	for f in bench/bench_*.py; do echo "== $$f"; $(PY) $$f || exit 1; done

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .hypothesis build *.egg-info

notebooks: $(STAMP)
	mkdir -p notebooks/_build
	for f in notebooks/[0-9][0-9]_*.py; do \
	  nb=$${f%.py}.ipynb; \
	  $(VENV)/bin/jupytext --quiet --to ipynb --output $$nb $$f || exit 1; \
	  $(VENV)/bin/jupyter nbconvert --execute --to html --ExecutePreprocessor.kernel_name=python3 \
	    --ExecutePreprocessor.timeout=300 --output-dir notebooks/_build $$nb || exit 1; \
	done

report: $(STAMP)
	$(PY) -m knotlab report --out report.html
