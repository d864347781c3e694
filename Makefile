# Two commands do all the set-up on a fresh clone (see README.md):
#   make reproduce   the main job: data, baselines, scores, leaderboard
#   make test        the test suite
# Both create .venv and install the pinned dependencies (constraints.txt pins torch==2.13.0,
# a CPU build; pyproject.toml keeps normal ranges for people installing the package).

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DATA ?= 1.0
RESULTS ?= results

.PHONY: venv reproduce test lint bench clean

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -e ".[dev]"
	touch $(STAMP)

venv: $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest

lint: $(STAMP)
	$(BIN)/ruff check .

reproduce: $(STAMP)
	$(BIN)/hint-gen agents eval --episodes 10 --seed 0
	$(BIN)/hint-gen render --intent adversarial --seed 0 --out $(RESULTS)/episode-adversarial.png

bench: $(STAMP)
	$(BIN)/python bench/run_all.py

clean:
	rm -rf $(VENV) $(RESULTS) .pytest_cache .ruff_cache
