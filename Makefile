# Two commands do all the set-up: `make demo` (main job) and `make test` (test suite).
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

$(BIN)/sphjax: pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[test]"
	touch $(BIN)/sphjax

.PHONY: install demo demo-fine demo-3d test bench
install: $(BIN)/sphjax

# the main job: a 2D cross-shore tsunami onto a shore with a building, with and without an
# offshore breakwater, 4 jittered members each (about 9 minutes on 2 CPU cores)
demo: install
	$(BIN)/sphjax compare configs/tsunami_shore_2d.yaml --without breakwater --out runs/demo --force

# the same at twice the resolution (about 8x the time: for a GPU or a long afternoon)
demo-fine: install
	$(BIN)/sphjax compare configs/tsunami_shore_2d.yaml --without breakwater --out runs/demo_fine --force \
		--set particles.spacing=0.003125

# the coarser 3D bay (d/dx = 4: it does not resolve the wave), 2 members each
demo-3d: install
	$(BIN)/sphjax compare configs/tsunami_coast_3d.yaml --without breakwater --members 2 --out runs/demo_3d --force

test: install
	$(BIN)/python -m pytest -n 2 --dist loadgroup -q

bench: install
	$(BIN)/sphjax bench
