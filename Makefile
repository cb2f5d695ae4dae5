# gaitopt: `make demo` solves the paper's study, `make test` runs the tests.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test install figures bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[test]"
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/gaitopt solve --out out/demo

# figures for the docs: solve the default case, small PNGs + GIF into docs/figures (commit-sized)
figures: $(STAMP)
	$(BIN)/gaitopt solve --quiet --out out/figures
	$(BIN)/gaitopt plot out/figures --out docs/figures --formats png --dpi 100 --steps 2
	$(BIN)/gaitopt snapshots out/figures --out docs/figures --formats png --dpi 100
	$(BIN)/gaitopt animate out/figures --out docs/figures --dpi 80 --no-mp4
	$(BIN)/gaitopt replay out/figures --steps 6 --fps 20 --video docs/figures/replay.gif
	$(BIN)/gaitopt report out/figures

test: $(STAMP)
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/python bench/run.py

clean:
	rm -rf out .pytest_cache
