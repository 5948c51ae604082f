# Two commands do all the set-up: `make demo` (main job) and `make test` (test suite).
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

$(BIN)/sphjax: pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[test]"
	touch $(BIN)/sphjax

.PHONY: install demo test bench
install: $(BIN)/sphjax

# the main job: a 3D tsunami onto the bundled bay coast, with and without its breakwater
demo: install
	$(BIN)/sphjax compare configs/tsunami_coast_3d.yaml --without breakwater --out runs/demo --force

test: install
	$(BIN)/python -m pytest -n 2 --dist loadgroup -q

bench: install
	$(BIN)/sphjax bench
