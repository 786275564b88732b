# Two commands on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test bench lint format clean

$(STAMP): pyproject.toml codec/pyproject.toml
	@echo "==> setting up $(VENV) with $(PYTHON)"
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	@echo "==> installing emberline and its dependencies into $(VENV) (about a minute)"
	@$(BIN)/python -m pip install --quiet --upgrade pip
	@$(BIN)/python -m pip install --quiet -e ./codec -e '.[test]'
	@touch $(STAMP)
	@echo "==> $(VENV) is ready"

# The live map's address (make demo DEMO_HTTP=127.0.0.1:8090 when 8080 is taken).
DEMO_HTTP ?= 127.0.0.1:8080

demo: $(STAMP)
	$(BIN)/emberline swarm --agents 4 --scenario wind-driven --duration 60 --loss 0.1 --out runs/demo \
		--ground --http $(DEMO_HTTP) --geojson runs/demo/perimeter.geojson --kml runs/demo/perimeter.kml

# Two pytest workers: the tests marked slow (processes, whole missions) share one xdist group,
# so they run one at a time on one worker while the other takes the rest.
PYTEST_WORKERS ?= 2

test: $(STAMP)
	$(BIN)/python -m pytest -q -n $(PYTEST_WORKERS) --dist loadgroup

bench: $(STAMP)
	$(BIN)/python -m bench

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports

format: $(STAMP)
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

clean:
	rm -rf $(VENV) runs .pytest_cache .hypothesis
