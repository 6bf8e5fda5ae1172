# vcreature: `make run` and `make test` bootstrap .venv from requirements.lock when needed.
PYTHON ?= python3
VENV := .venv
STAMP := $(VENV)/.installed
BIN := $(VENV)/bin

.PHONY: run test bench soak lint clean skin

$(STAMP): requirements.lock pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements.lock
	$(BIN)/python -m pip install --quiet --no-deps -e .
	@touch $(STAMP)

run: $(STAMP)
	$(BIN)/vcreature run

test: $(STAMP)
	@.ci/system-deps
	$(BIN)/python -m pytest -q -rs -n 2 --dist loadfile

bench: $(STAMP)
	$(BIN)/python -m app.entry.bench
	$(BIN)/python -m app.entry.window_bench
	$(BIN)/python -m app.entry.devices_bench
	$(BIN)/python -m app.entry.study_bench

# Rebuild the creature's skin mesh (assets/creature_skin.npz) after changing assets/creature.toml.
skin: $(STAMP)
	$(BIN)/python -m app.render.skin

soak: $(STAMP)
	$(BIN)/python -m app.kiosk.soak --hours 1

lint: $(STAMP)
	$(BIN)/ruff check app tests

clean:
	rm -rf $(VENV)
