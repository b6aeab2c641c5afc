# phydrl-bench. Two commands do everything on a fresh machine:
#   make bench SCENARIO=cartpole_nominal   (BUDGET=smoke for a quick look)
#   make test
# Both run `make setup` first when the virtual environment or the FMUs are missing
# or older than the files they are built from.

PYTHON_SYS ?= python3
VENV       := .venv
PY         := $(VENV)/bin/python
STAMP      := $(VENV)/.installed
# Every folder fmus/<model>/ with a modelDescription.xml is built into fmus/build/<model>.fmu
# (FMI 3.0), one with a modelDescription_fmi2.xml also into fmus/build/<model>_fmi2.fmu
# (FMI 2.0), with the part every model shares (fmus/common/).
FMU_MODELS := $(patsubst fmus/%/modelDescription.xml,%,$(wildcard fmus/*/modelDescription.xml))
FMI2_MODELS := $(patsubst fmus/%/modelDescription_fmi2.xml,%,$(wildcard fmus/*/modelDescription_fmi2.xml))
FMUS       := $(FMU_MODELS:%=fmus/build/%.fmu) $(FMI2_MODELS:%=fmus/build/%_fmi2.fmu)

SCENARIO  ?= cartpole_nominal
BUDGET    ?= full
EXECUTOR  ?= local
WORKERS   ?=
RUN       ?=
RUNS      ?=
SUMMARY_ARGS ?=
PHYDRL_BENCH_RESULTS ?= $(CURDIR)/results
PYTEST_ARGS ?=
MODULES   ?=

.PHONY: setup fmus test bench tables summary perf lint format list clean video mutate docs docs-serve paper

setup: $(STAMP) $(FMUS)

$(STAMP): pyproject.toml constraints.txt
	test -x $(PY) || $(PYTHON_SYS) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c constraints.txt -e '.[dev,ray,sb3,docs]'
	touch $(STAMP)

fmus: $(FMUS)

.SECONDEXPANSION:
fmus/build/%.fmu: $$(wildcard fmus/%/*.c fmus/%/*.h fmus/%/*.xml fmus/common/*.c fmus/common/*.h) fmus/build_fmu.py $(STAMP)
	$(PY) fmus/build_fmu.py $* --out $@

fmus/build/%_fmi2.fmu: $$(wildcard fmus/%/*.c fmus/%/*.h fmus/%/*.xml fmus/common/*.c fmus/common/*.h) fmus/build_fmu.py $(STAMP)
	$(PY) fmus/build_fmu.py $* --fmi 2 --out $@

test: setup
	$(PY) -m pytest $(PYTEST_ARGS)

# `make bench` writes below the repository's results/ (or $PHYDRL_BENCH_RESULTS where
# set); `python -m benchmark run` alone writes below ./results of its current directory.
# A relative RUN= is taken from the directory make runs in (CURDIR: the repository).
bench: setup
	PHYDRL_BENCH_RESULTS="$(PHYDRL_BENCH_RESULTS)" $(PY) -m benchmark run $(SCENARIO) --budget $(BUDGET) --executor $(EXECUTOR) $(if $(WORKERS),--workers $(WORKERS))

tables: setup
	@test -n "$(RUN)" || { echo "usage: make tables RUN=results/<scenario>/<run-id>"; exit 2; }
	$(PY) -m benchmark tables "$(abspath $(RUN))"

# One table of chosen rows of several runs: RUNS="results/a/<id> results/b/<id>", and
# SUMMARY_ARGS="--conditions ... --columns ... --agents ... --out DIR" (see --help).
summary: setup
	@test -n "$(RUNS)" || { echo "usage: make summary RUNS=\"results/<scenario>/<run-id> ...\" [SUMMARY_ARGS=\"--conditions ... --out DIR\"]"; exit 2; }
	$(PY) -m benchmark summary $(foreach r,$(RUNS),"$(abspath $(r))") $(SUMMARY_ARGS)

video: setup
	@test -n "$(RUN)" || { echo "usage: make video RUN=results/<scenario>/<run-id>"; exit 2; }
	MUJOCO_GL=egl $(PY) -m benchmark video $(RUN)

# Mutation testing of the modules behind published numbers (not part of CI; tens of
# minutes): MODULES="metrics tables ..." picks some, MUTATE_DIR the scratch folder.
mutate: setup
	$(PY) tests/mutation/mutate.py $(MODULES)

perf: setup
	$(PY) -m benchmark.perf $(if $(ONLY),--only $(ONLY))

# The docs site (mkdocs.yml, docs/): built with --strict, so a broken link, a missing page
# or a page left out of the navigation fails; served at http://127.0.0.1:8000.
docs: setup
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs build --strict

docs-serve: setup
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs serve

# Every results page of docs/results/ from its runs (hours): for each page and scenario of
# $(PAGES), run or resume the scenario at its full budget (EXECUTOR=ray, WORKERS=n as for
# bench), certify it where the page asks, then rewrite the page's block of that run and
# its figures (python -m benchmark report); the rest of each page is kept.
PAGES := docs/results/pages.yaml
PAPER_DIR := $(PHYDRL_BENCH_RESULTS)/paper

paper: setup
	mkdir -p "$(PAPER_DIR)"
	$(PY) -c 'import sys, yaml; [print(page, e["scenario"], int(e.get("certify", False))) for page, runs in yaml.safe_load(open(sys.argv[1])).items() for e in runs]' $(PAGES) > "$(PAPER_DIR)/runs.txt"
	while read page scenario certify; do \
	  PHYDRL_BENCH_RESULTS="$(PHYDRL_BENCH_RESULTS)" $(PY) -m benchmark run $$scenario --budget full --executor $(EXECUTOR) $(if $(WORKERS),--workers $(WORKERS)) > "$(PAPER_DIR)/run.log" || { cat "$(PAPER_DIR)/run.log"; exit 1; }; \
	  run=$$(sed -n 's/^run folder: //p' "$(PAPER_DIR)/run.log"); \
	  if [ "$$certify" = 1 ]; then $(PY) -m benchmark certify "$$run" || exit 1; fi; \
	  $(PY) -m benchmark report "$$run" --out docs/results/$$page.md || exit 1; \
	done < "$(PAPER_DIR)/runs.txt"

list: setup
	$(PY) -m benchmark list

lint: setup
	$(PY) -m ruff check benchmark agents tests fmus
	$(PY) -m ruff format --check benchmark agents tests fmus

format: setup
	$(PY) -m ruff format benchmark agents tests fmus
	$(PY) -m ruff check --fix benchmark agents tests fmus

clean:
	rm -rf fmus/build .pytest_cache
