# Two commands: `make demo` (the study) and `make test`. Both build .venv on first use,
# and try to build the optional C++ library of exact second derivatives (`make ext`).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
PEERS_VENV := .venv-peers
PEERS_STAMP := $(PEERS_VENV)/.installed

.PHONY: demo test test-slow lint bench robustness peers mujoco ext clean

EXT_LIB := src/tripod_opt/model/_rnea2.so
EXT_DEPS := $(VENV)/.ext-installed

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP) ext
	$(BIN)/tripod-opt run experiments/paper_baseline.toml
	$(BIN)/tripod-opt run experiments/optimal_gait.toml

# pytest on two processes (pytest-xdist); --dist loadfile keeps each test module in one process, so its
# module-scoped fixtures (the built and solved problems the module's tests share) are built once.
# The checks marked slow (the robustness cases re-run with IPOPT's path perturbed, a study swept end to end,
# a whole run with every figure, two end-to-end diagnoses) are `make test-slow`; CI (.ci/run) runs both.
test: $(STAMP) ext
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/python -m pytest -n 2 --dist loadfile -m "not slow"

test-slow: $(STAMP) ext
	$(BIN)/python -m pytest -n 2 -m slow  # --dist load: tests of one module in parallel

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks

bench: $(STAMP) ext
	$(BIN)/pip install --quiet -e '.[bench]'
	$(BIN)/python benchmarks/bridge.py
	$(BIN)/python benchmarks/solve_time.py
	$(BIN)/python benchmarks/second_order.py
	$(BIN)/python benchmarks/run_time.py
	$(BIN)/python benchmarks/warm_sqp.py

# The headline problem varied (strides, footholds, orders, cycle times, branches, margins, grids, objectives,
# infeasible cases): a table of status, iterations, τ² ratio and margins; exit 1 if a case has not the expected outcome
robustness: $(STAMP) ext
	$(BIN)/python benchmarks/robustness.py

# Optional: a failed build does not fail make; tripod_opt then keeps its finite-difference Hessians.
ext: $(STAMP)
	@$(MAKE) --no-print-directory --silent $(EXT_LIB) || echo "make ext: $(EXT_LIB) not built (reason above); second derivatives fall back to finite differences"

# touched even when pip fails (offline): csrc/build.sh then looks for Eigen elsewhere, and a retry waits for pyproject.toml
$(EXT_DEPS): pyproject.toml $(STAMP)
	$(BIN)/pip install --quiet -e '.[ext]' || echo "make ext: the ext extra (Eigen headers) did not install"
	touch $@

$(EXT_LIB): csrc/rnea2.cpp csrc/build.sh $(EXT_DEPS)
	csrc/build.sh $(BIN)/python $@

# Crocoddyl beside ours (benchmarks/peers.py). Its own environment: the peers extra pins pin 4.0.0 (see pyproject.toml).
$(PEERS_STAMP): pyproject.toml
	$(PYTHON) -m venv $(PEERS_VENV)
	$(PEERS_VENV)/bin/pip install --quiet --upgrade pip
	$(PEERS_VENV)/bin/pip install --quiet -e '.[peers]'
	touch $(PEERS_STAMP)

peers: $(PEERS_STAMP)
	$(PEERS_VENV)/bin/python benchmarks/peers.py

# MuJoCo beside our forward simulation (benchmarks/mujoco_replay.py, docs/peers.md): the mujoco extra goes into
# .venv itself, as it pins no Pinocchio of its own
mujoco: $(STAMP) ext
	$(BIN)/pip install --quiet -e '.[mujoco]'
	$(BIN)/python benchmarks/mujoco_replay.py

clean:
	rm -rf $(VENV) $(PEERS_VENV) results $(EXT_LIB)
