# vfa - two commands matter: `make demo` (main job) and `make test` (tests). Both install .venv.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
VFA    := $(VENV)/bin/vfa
OUT    ?= out
STAMP  := $(VENV)/.installed
# small matrices: single-threaded BLAS is faster (see sim/cli.py)
export OPENBLAS_NUM_THREADS ?= 1
export OMP_NUM_THREADS ?= 1

.PHONY: install demo test lint trim-grid tables codegen bench reproduce robustness campaigns clean

install: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test,aircraft,embedded]'
	touch $(STAMP)

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/lint-imports

test: $(STAMP) lint
	$(PY) -m pytest -n auto --dist loadgroup

trim-grid: $(STAMP)
	$(VFA) trim-grid --out $(OUT)

tables: trim-grid
	$(VFA) tables --grid $(OUT)/trim_grid.json --out $(OUT)

codegen: tables
	$(VFA) codegen --out build/codegen --tables $(OUT)/tables.json

demo: $(STAMP)
	$(VFA) demo --out $(OUT)

bench: $(STAMP)  # writes sim/BENCH.md
	$(PY) -m vfa.sim.bench

# full-length thesis scenarios (12 min on an idle 2-core machine), writes sim/RESULTS.md
reproduce: $(STAMP)
	$(PY) -m vfa.sim.reproduce --out $(OUT)/reproduce

# time-delay margin and noise response (issue 25.5): the thesis cases and 50 samples of each
# actuator campaign; resumable; writes the robustness section of sim/RESULTS.md (which
# `make reproduce` keeps) and $(OUT)/robustness/robustness.png
robustness: $(STAMP)
	$(PY) -m vfa.sim.analysis.robustness_results run --out $(OUT)/robustness --samples 50
	$(PY) -m vfa.sim.analysis.robustness_results write $(OUT)/robustness

# the Monte Carlo campaigns (1000 samples each, 2990 s runs, every one with the clairvoyant
# reference) and the four random-plant campaigns of relative degree 1-4 (500 plants x 3
# controllers, 120 s runs, python backend: a plant per run); resumable, rerun to continue;
# reports (report.md "Does adaptation pay?", payoff.parquet, payoff_map.png) in
# $(OUT)/campaign-*; times in sim/campaign/README.md
campaigns: $(STAMP)
	$(VFA) campaign campaigns/actuators.toml --out $(OUT)/campaign-actuators
	$(VFA) campaign campaigns/actuators_first_order.toml --out $(OUT)/campaign-first-order
	$(VFA) campaign campaigns/actuators_fast_first_order.toml --out $(OUT)/campaign-fast-first-order
	$(VFA) campaign campaigns/actuators_box2.toml --out $(OUT)/campaign-actuators-box2
	$(VFA) campaign campaigns/actuators_first_order_box2.toml --out $(OUT)/campaign-first-order-box2
	for r in 1 2 3 4; do $(VFA) campaign campaigns/random_r$$r.toml \
	    --out $(OUT)/campaign-random-r$$r || exit 1; done

clean:
	rm -rf build $(OUT) .pytest_cache .ruff_cache .hypothesis
