# Two commands: `make run` (the main job) and `make test` (lint and the test suite).
# Both set up .venv from the pinned lists first (scripts/setup.sh).
VENV := .venv
BIN := $(VENV)/bin

.PHONY: setup run test lint

setup:
	bash scripts/setup.sh

run: setup
	$(BIN)/tether demo --scenario paper_80km_1000kg

lint: setup
	$(BIN)/ruff check .

test: lint
	$(BIN)/python -m pytest
