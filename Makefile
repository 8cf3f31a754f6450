# The whole set-up: `make demo` runs the demo, `make test` runs the tests.
# Each creates/updates the local .venv and installs what it needs.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test bench soak clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/groundnav demo

test: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 --dist loadgroup

bench: $(STAMP)
	$(BIN)/vehicle-sim bench

# One hour of `vehicle-sim run --speed 8` under a ground station (tests/soak.py): exits 1
# if RSS grows 5 % or more, a heartbeat gap exceeds 1.5 s or a telemetry rate drifts > 10 %.
soak: $(STAMP)
	$(BIN)/python -m tests.soak --duration-s 3600 --speed 8 --json soak.json

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
