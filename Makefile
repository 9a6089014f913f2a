# Two entry points a newcomer needs: `make run` (the main job) and `make test`.
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= runs/guide-dog-$(shell date +%Y%m%d-%H%M%S)

.PHONY: run test lint typecheck unit study bench clean browser

$(BIN)/activate:
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(VENV)/.core: $(BIN)/activate pyproject.toml
	$(BIN)/python -m pip install -q -e .
	touch $@

$(VENV)/.dev: $(BIN)/activate pyproject.toml
	$(BIN)/python -m pip install -q -e '.[dev,drivers,monitor,cluster]'
	touch $@ $(VENV)/.core

run: $(VENV)/.core
	$(BIN)/ilead run guide-dog --out $(OUT)

lint: $(VENV)/.dev
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks

typecheck: $(VENV)/.dev
	$(BIN)/mypy

# The monitor's browser test drives Debian's Chromium; as root (CI) it is installed here,
# elsewhere the test says it is skipped and why.
browser:
	@command -v chromium >/dev/null 2>&1 || { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1 \
	  && (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver >/dev/null) \
	  || echo "chromium not installed: the browser test will be skipped"; }

# The long studies (every BARN world, the whole generated family) are marked `study`:
# CI runs a sample of each (the `slow` tests), `make study` runs them all.
unit: $(VENV)/.dev browser
	$(BIN)/python -m pytest -q -p no:cacheprovider -m "not study"

study: $(VENV)/.dev
	$(BIN)/python -m pytest -q -p no:cacheprovider -m study

test: lint typecheck unit

bench: $(BIN)/activate
	$(BIN)/python -m pip install -q -e '.[bench,cluster]'
	$(BIN)/python -m benchmarks

clean:
	rm -rf $(VENV) runs .mypy_cache .ruff_cache .pytest_cache
