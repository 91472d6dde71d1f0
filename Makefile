# athlete-opt: `make demo` and `make test` work on a fresh machine (they create .venv).
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: venv demo view test test-all bench lint urdf clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	MPLBACKEND=Agg $(PY) examples/ledge_climb.py --out out/demo

# the demo's run in 3D in the browser (http://127.0.0.1:8080; Ctrl-C stops)
view: $(STAMP)
	$(VENV)/bin/athlete-opt view out/demo

test: $(STAMP)
	MPLBACKEND=Agg $(PY) -m pytest -q -m "not slow"

test-all: $(STAMP)
	MPLBACKEND=Agg $(PY) -m pytest -q

bench: $(STAMP)
	MPLBACKEND=Agg $(PY) benchmarks/run_all.py

lint: $(STAMP)
	$(VENV)/bin/ruff check athlete_opt tests examples benchmarks robot_model
	$(VENV)/bin/ruff format --check athlete_opt tests examples benchmarks robot_model

urdf: $(STAMP)
	$(PY) robot_model/generate_urdf.py

clean:
	rm -rf $(VENV) out .pytest_cache build *.egg-info
