# `make test` and `make demo` create or refresh the virtual environment themselves.
VENV ?= .venv
PY := $(VENV)/bin/python
PIP := $(VENV)/bin/pip
OUT ?= demo-out
# The real Cornell photos the bundled model learns from (labels beside them); only its weights are kept.
DATA ?= ../shared/data/cornell-sample

.PHONY: venv test demo model bench clean

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip
	# torch first: a bare `torch` requirement would pull the multi-GB CUDA build.
	$(PIP) install --quiet "torch==2.13.0"
	$(PIP) install --quiet -e .
	touch $@

# The test tools (pytest, pandas, import-linter) only where the tests run: the demo's first run is 10 s shorter.
$(VENV)/.installed-test: $(VENV)/.installed
	$(PIP) install --quiet -e ".[test]"
	touch $@

venv: $(VENV)/.installed

test: $(VENV)/.installed-test
	$(PY) -m pytest -q

demo: venv
	$(VENV)/bin/pix2grasp demo $(OUT)

# The bundled generator (pix2grasp/generators/pix2pix/bundled/): synthetic scenes, then DATA; seeded.
model: venv
	$(PY) -m pix2grasp.bundling $(DATA) --work model-work

bench: venv
	$(PIP) install --quiet -e ".[bench]"
	for f in benchmarks/bench_*.py; do $(PY) $$f; done

clean:
	rm -rf $(VENV) $(OUT) model-work .pytest_cache
