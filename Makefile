# clampopt — every target runs inside .venv (created by `make venv`).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
CONFIG ?= configs/pocket.yaml
STEM := $(basename $(notdir $(CONFIG)))
# folder of the result files (the CLI's default paths follow it through the environment)
RESULTS ?= results
export CLAMPOPT_RESULTS_DIR = $(RESULTS)
STUDY_DIR := $(RESULTS)/$(STEM)
# The study: the passes PASSES of CONFIG (all, a range A-B or one pass N: a partial study is a
# range), in chunks of CHUNK passes (one process each, parallel with make -j), then its
# schedule. The pass count comes from the config (`clampopt info CONFIG --passes`). There is no
# other bookkeeping than the per-pass result files: each chunk runs `optimize --skip-existing`,
# which reuses a pass only when its stored input digest (config content, options, result
# schema) matches and recomputes the others, so no CHUNK or range can mark a pass done that
# was not computed, and an edited config or OPTIMIZE_ARGS recomputes what it changes.
# Continuation (optimizer.global_search_every, 16 in the examples): a chunk that starts on an
# anchor pass (1, 17, 33, ...) needs nothing from the chunk before it; any other CHUNK gives the
# same answers but a chunk then first recomputes (or reads) the passes back to its anchor.
# 16, one anchor's passes: the -j jobs stay busy to the end (99 passes in chunks of 32 left one
# job alone with the third chunk for a third of the thin-wall study); more, shorter chunks cost
# a process start each (about 2 s).
PASSES ?= all
CHUNK ?= 16
ifdef N_PASSES
$(error N_PASSES is gone: the pass count comes from the config; use PASSES=A-B for a partial study)
endif
OPTIMIZE_ARGS ?=
# an uncertainty set applied to CONFIG (docs/robustness.md): every pass and the schedule over it
UNCERTAINTY ?=
UNC_ARG := $(if $(UNCERTAINTY),--uncertainty $(UNCERTAINTY))
# prerequisite that sets up the environment (tests running inside it set VENV_DEP= BIN=...)
VENV_DEP ?= $(STAMP)

.PHONY: venv test test-fast bench bench-study static optimize all-passes clean validate snakemake

venv: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	@echo "building the compiled kernels once (numba cache; about a minute on 2 cores)"
	$(BIN)/clampopt optimize configs/pocket.yaml --pass first --no-plots --quiet --no-margins \
	  -o $(VENV)/warmup/optimize.h5 > /dev/null
	$(BIN)/clampopt simulate configs/pocket.yaml --pass first --time-domain --no-plots \
	  -o $(VENV)/warmup/simulate.h5 > /dev/null 2>&1
	$(BIN)/clampopt stability configs/pocket-gcode.yaml --pass first --no-plots \
	  -o $(VENV)/warmup/stability.h5 > /dev/null 2>&1 || [ $$? -eq 3 ]
	CLAMPOPT_CACHE_DIR=off $(BIN)/clampopt stability configs/thin-wall.yaml --pass first \
	  --clamp-forces 216,316,242,89 --no-plots -o $(VENV)/warmup/flexible.h5 > /dev/null 2>&1 || [ $$? -eq 3 ]
	touch $(STAMP)

# the whole suite (CI); test-fast leaves out the tests marked slow (pyproject.toml). Both run
# on every core (pytest-xdist; TEST_JOBS=0 runs in this process, e.g. for a debugger)
TEST_JOBS ?= auto
test: $(STAMP)
	$(BIN)/python -m pytest -n $(TEST_JOBS) --dist worksteal

test-fast: $(STAMP)
	$(BIN)/python -m pytest -n $(TEST_JOBS) --dist worksteal -m "not slow"

bench: $(STAMP)
	$(BIN)/python benchmarks/bench.py

bench-study: $(STAMP)
	$(BIN)/python benchmarks/bench.py --study

static: $(STAMP)
	$(BIN)/clampopt static $(CONFIG) --pass first

optimize: $(STAMP)
	$(BIN)/clampopt optimize $(CONFIG) $(OPTIMIZE_ARGS)

# First the pass range (from PASSES and the config's pass count), then the chunks in a sub-make
# (so -j runs them in parallel), then the schedule of the range. Exit status 4 of a chunk (a
# pass with no stable clamp forces up to the ceiling) is a result, recorded in its file, not a
# failure. Progress: plain lines on stderr (parallel chunks share the terminal).
all-passes: $(VENV_DEP)
	@n=$$($(BIN)/clampopt info $(CONFIG) --passes) || exit 2; p='$(PASSES)'; \
	case "$$p" in all) first=1; last=$$n;; *-*) first=$${p%-*}; last=$${p#*-};; *) first=$$p; last=$$p;; esac; \
	$(MAKE) --no-print-directory _study FIRST=$$first LAST=$$last

ifdef FIRST
CHUNK_TARGETS := $(addprefix _chunk-,$(shell seq $(FIRST) $(CHUNK) $(LAST)))
endif
.PHONY: _study $(CHUNK_TARGETS)

_study: $(CHUNK_TARGETS)
	$(BIN)/clampopt schedule $(CONFIG) --pass $(FIRST)-$(LAST) $(UNC_ARG) $(SCHEDULE_ARGS)

$(CHUNK_TARGETS): _chunk-%:
	@last=$$(( $* + $(CHUNK) - 1 )); if [ $$last -gt $(LAST) ]; then last=$(LAST); fi; \
	PYTHONUNBUFFERED=1 CLAMPOPT_PROGRESS=plain $(BIN)/clampopt optimize $(CONFIG) --pass $*-$$last --skip-existing \
	  --no-plots $(UNC_ARG) $(OPTIMIZE_ARGS) || [ $$? -eq 4 ]

# The same study through Snakemake (needs `pip install -e '.[workflow]'`; see docs/studies.md)
CORES ?= 2
snakemake: $(VENV_DEP)
	$(BIN)/snakemake -s workflow/Snakefile --cores $(CORES) --config CONFIG=$(CONFIG) PASSES=$(PASSES) \
	  CHUNK=$(CHUNK) RESULTS=$(RESULTS) CLAMPOPT=$(abspath $(BIN))/clampopt "OPTIMIZE_ARGS=$(OPTIMIZE_ARGS)"

clean:
	rm -rf $(VENV) results/*/

# Fast checks against the nonlinear verdict over the validation study (docs/validation.md,
# benchmarks/validation_results.csv; a few minutes)
validate: $(STAMP)
	$(BIN)/python benchmarks/validate_checks.py
