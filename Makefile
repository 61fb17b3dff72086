# Two commands do everything on a fresh machine (Python 3.11):
#   make demo   -- the main job on the built-in default
#   make test   -- lint (ruff), type checks (mypy), the full test suite (pytest)
# Both create .venv when it is missing.

PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   ?= .venv
BIN     = $(VENV)/bin
STAMP   = $(VENV)/.installed-stamp

.PHONY: demo test lint typecheck bench clean venv

# the interface packages built into the venv (tools/build_interfaces.py: ~1-2 min, skipped when
# their sources did not change); tf2_msgs only for the tests (a ROS 2 install has the real one)
INTERFACES = parachute_ros_interfaces tests/interfaces/tf2_msgs

$(STAMP): pyproject.toml setup.py setup.cfg $(shell find $(INTERFACES) -type f)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[ros,test,fast,foxglove,interfaces,campaign]"
	$(BIN)/python tools/build_interfaces.py $(INTERFACES)
	$(BIN)/parachute-ros warmup
	touch $(STAMP)

venv: $(STAMP)

lint: $(STAMP)
	$(BIN)/ruff check parachute_ros tests benchmarks tools

typecheck: $(STAMP)
	$(BIN)/mypy parachute_ros

test: $(STAMP)
	$(BIN)/ruff check parachute_ros tests benchmarks tools
	$(BIN)/mypy parachute_ros
	$(BIN)/python -m pytest -q -p no:cacheprovider --durations=30 tests

demo: $(STAMP)
	$(BIN)/parachute-ros demo --out demo_out --force

bench: $(STAMP)
	$(BIN)/python benchmarks/run_all.py

clean:
	rm -rf $(VENV) build *.egg-info demo_out .mypy_cache .ruff_cache
