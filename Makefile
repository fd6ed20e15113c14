# Two commands: `make run` (the main job) and `make test` (lint and the test suite).
# Both set up .venv from the pinned lists first (scripts/setup.sh).
VENV := .venv
BIN := $(VENV)/bin

.PHONY: setup run test lint

setup:
	bash scripts/setup.sh

run: setup
	$(BIN)/tether simulate --length-km 80 --mass-kg 1000 --duration-s 5310

lint: setup
	$(BIN)/ruff check .

test: lint
	$(BIN)/python -m pytest
