# scenekit: `make demo` and `make test` each install everything they need first.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
OUT    ?= out/demo

.PHONY: install demo test check lint-samples bench clean

install: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $@

## Round trip on a Sionna example scene: convert, assign materials, retrace, compare.
demo: install
	$(BIN)/scenekit doctor
	$(BIN)/scenekit convert sionna:simple_street_canyon -o $(OUT)/street_canyon --force
	$(BIN)/scenekit materials assign $(OUT)/street_canyon -o $(OUT)/street_canyon_rules --force --frequency 28GHz
	$(BIN)/python bench/roundtrip.py simple_street_canyon munich
	@echo "demo scene dirs are in $(OUT)/"

## The test suite (real Sionna RT on the CPU, real Open3D), then ruff and mypy.
test: install
	$(BIN)/python -m pytest -q
	$(MAKE) --no-print-directory check

check: install
	$(BIN)/ruff check scenekit tests bench
	$(BIN)/mypy

bench: install
	$(BIN)/python bench/roundtrip.py

clean:
	rm -rf $(OUT) .pytest_cache .mypy_cache .ruff_cache
