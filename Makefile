# Two commands on a fresh machine: `make demo` (the main job) and `make test`.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test install clean urdf bench results docs screenshot

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	# the sources' bytecode, written now: where PYTHONDONTWRITEBYTECODE is set, an editable
	# install would compile every module again on every run (0.1-0.2 s of `bpfps plan`)
	$(BIN)/python -m compileall -q src
	# pyroboplan, a bench compare baseline: its release pins pin 4.0.0 and drake, so it is
	# installed without its dependencies (its planning code runs on our pin 4.1)
	$(BIN)/python -m pip install --quiet --no-deps pyroboplan==1.3.1
	# compile the numba kernels once into their cache (about 10 min on 2 cores), so that no
	# later run pays for it: the kernel (PUMA) and bounded Coal (a mesh robot)
	$(BIN)/bpfps plan paper-table5 --out $(VENV)/.compile > /dev/null
	$(BIN)/bpfps plan ur5-crates --out $(VENV)/.compile > /dev/null
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/bpfps demo

test: $(STAMP)
	$(BIN)/ruff check src tests scripts
	$(BIN)/ruff format --check src tests scripts
	$(BIN)/python -m pytest

urdf: $(STAMP)
	$(BIN)/bpfps urdf --out urdf

bench: $(STAMP)
	$(BIN)/bpfps bench checks

results: $(STAMP)
	mkdir -p docs/results
	$(BIN)/bpfps bench checks > docs/results/checks.md
	$(BIN)/bpfps bench table3 --runs 100 --out docs/results/table3 --quiet > /dev/null
	$(BIN)/bpfps bench table4 --runs 100 --out docs/results/table4 --quiet > /dev/null
	$(BIN)/bpfps bench table6 --runs 100 --out docs/results/table6 > /dev/null
	$(BIN)/bpfps bench table6 --runs 20 --config default \
		--scenario paper-table5,arms-swap-sides,shared-shelf,narrow-gap \
		--out docs/results/table6-default > /dev/null
	$(BIN)/bpfps bench workspace --out docs/results/workspace > /dev/null
	$(BIN)/bpfps bench compare --runs 20 --out docs/results/compare > /dev/null
	$(BIN)/bpfps bench arm --runs 20 --out docs/results/arm --quiet > /dev/null
	$(BIN)/bpfps bench repulsion-sweep --runs 20 --quiet > docs/results/repulsion_sweep.md

docs: $(STAMP)
	# the site, offline, warnings as errors (the notebooks execute as its tutorials)
	$(BIN)/sphinx-build -W --keep-going -b html docs docs/_build/html

screenshot: demo
	$(BIN)/python scripts/screenshot.py out/demo/replay.html docs/replay.png

clean:
	rm -rf $(VENV) build src/*.egg-info docs/_build docs/api/generated
