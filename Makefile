# Two entry points: `make train` (main job, default config) and `make test`.
# Both create .venv on first use. torch is pinned first: an open range would pull a CUDA build.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup train test lint bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet torch==2.13.0
	$(BIN)/pip install --quiet -e ".[dev,ray,marl,rllib,export]"
	touch $(STAMP)

setup: $(STAMP)

train: $(STAMP)
	$(BIN)/python -m primer_il.train

# The tests run on every core (pytest-xdist); worksteal keeps both busy to the end, where the
# longest tests (the crash-recovery runs, the wheel) would otherwise leave one core idle.
test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/python -m pytest -n auto --dist worksteal

lint: $(STAMP)
	$(BIN)/ruff check . && $(BIN)/ruff format --check .

bench: $(STAMP)
	$(BIN)/python -m primer_env.bench
	$(BIN)/python -m primer_il.bench latency
	$(BIN)/python -m primer_il.bench labeling

clean:
	rm -rf $(VENV) .pytest_cache
