# SlipSole workspace front door.
#
# On a fresh clone `make test` (or demo, reproduce, bench) does all its own
# set-up: it creates .venv from requirements/lock.txt, then builds the ROS 2
# workspace with colcon. Both steps leave a stamp file and are skipped while the
# stamp is newer than its inputs, so once set up they cost nothing. A stamp
# carries the time its step started, so an input changed during the step (or
# within the same clock tick after it) still triggers the next run.
#
#   .venv/.stamp     <- requirements/lock.txt, requirements/top.txt
#   install/.stamp   <- .venv/.stamp, colcon.meta, each package's package.xml,
#                       setup.py, setup.cfg, CMakeLists.txt, resource/, msg/,
#                       config/, scenarios/
#
# Python packages are built with --symlink-install: install/ points back into
# src/, so editing or adding a .py file needs no rebuild; changing what is
# declared (package.xml, setup.py entry points, messages, data files) does.
#
# The environment (venv, AMENT_PREFIX_PATH/CMAKE_PREFIX_PATH with the venv
# prefix, install/setup.bash) lives in scripts/env.sh; a developer can
# `. scripts/env.sh` in a shell to get the same one.

SHELL := /bin/bash
.SHELLFLAGS := -e -o pipefail -c
.DEFAULT_GOAL := test
.DELETE_ON_ERROR:

# Interpreter that creates the venv (CPython 3.11: the ROS wheels are cp311).
PYTHON ?= python3
VENV := .venv
VENV_PY := $(CURDIR)/$(VENV)/bin/python
VENV_STAMP := $(VENV)/.stamp
INSTALL_STAMP := install/.stamp

# Extra arguments: `make test TESTS=tests/workspace/test_layout.py PYTEST_ARGS='-x'`,
# `make demo ARGS=...`.
TESTS ?= tests
PYTEST_ARGS ?=
# Two pytest-xdist workers, one per core; each test module runs whole on one worker (its
# module-scoped fixtures, node processes among them, are set up once), the costliest modules
# first (tests/conftest.py). `make test XDIST=` runs the suite in one process.
XDIST ?= -n 2 --dist loadscope
ARGS ?=
# Changing this (e.g. to a copying build) needs `make clean` first.
COLCON_BUILD_ARGS ?= --symlink-install

# Sourced by every target that runs something in the workspace.
ENV := . scripts/env.sh
ENV_NO_INSTALL := . scripts/env.sh --no-install

# What a colcon build depends on (directories too: adding or removing a file
# changes the directory's mtime). Python modules are not listed: with
# --symlink-install they are used from src/ directly.
BUILD_INPUTS := Makefile colcon.meta scripts/env.sh $(wildcard \
	src \
	src/*/package.xml src/*/setup.py src/*/setup.cfg src/*/CMakeLists.txt \
	src/*/resource src/*/resource/* \
	src/*/msg src/*/msg/*.msg src/*/srv src/*/srv/*.srv \
	src/*/config src/*/config/* src/*/scenarios src/*/scenarios/*)

.PHONY: help venv lock build test test-fast lint demo reproduce bench clean distclean

# The ROS-free cores that mypy checks (the rclpy nodes and the tools on top are not).
MYPY_TARGETS := src/slipsole_common/slipsole_common src/slipsole_sim/slipsole_sim \
	src/slipsole_detector/slipsole_detector src/slipsole_valves/slipsole_valves \
	src/slipsole_bags/slipsole_bags src/slipsole_calibration/slipsole_calibration

# help: list the targets.
help:
	@echo "make venv       create/update .venv from requirements/lock.txt"
	@echo "make lock       re-resolve requirements/top.txt into requirements/lock.txt"
	@echo "make build      venv + colcon build of src/ into install/"
	@echo "make test       build + lint + pytest -q tests, everything CI runs (default target)"
	@echo "make test-fast  build + pytest without system (process) and slow tests (< 1 min)"
	@echo "make lint       ruff (check + format --check) over the tree, mypy on the ROS-free cores"
	@echo "make demo       build + python -m slipsole_tools.demo"
	@echo "make reproduce  build + python -m slipsole_tools.reproduce"
	@echo "make bench      build + python -m slipsole_tools.bench"
	@echo "make clean      remove build/ install/ log/"
	@echo "make distclean  clean + remove .venv/ out/"

# venv: the Python environment with the ROS 2 wheels, from the lock file.
venv: $(VENV_STAMP)

# The venv is created with `python3 -m venv` and filled from the lock file;
# requirements/top.txt is then checked against it, extras included (a lock of
# pinned names cannot say ros-jazzy-rclpy[fastrtps]; the check makes sure that
# the extra's ros-rmw-fastrtps-cpp is there), and `pip check` is run.
$(VENV_STAMP): requirements/lock.txt requirements/top.txt scripts/check_requirements.py
	@echo "==> venv: $(VENV) from requirements/lock.txt"
	test -x $(VENV_PY) || $(PYTHON) -m venv $(VENV)
	touch $@.started
	$(VENV_PY) -m pip install --disable-pip-version-check --quiet -r requirements/lock.txt
	$(VENV_PY) scripts/check_requirements.py requirements/top.txt
	$(VENV_PY) -m pip check --disable-pip-version-check
	mv $@.started $@

# lock: re-resolve requirements/top.txt in a scratch venv and write
# requirements/lock.txt from it (then `make venv` installs the new set).
LOCK_VENV := build/lock-venv
lock:
	rm -rf $(LOCK_VENV)
	$(PYTHON) -m venv $(LOCK_VENV)
	$(LOCK_VENV)/bin/python -m pip install --disable-pip-version-check --quiet -r requirements/top.txt
	$(LOCK_VENV)/bin/python scripts/check_requirements.py requirements/top.txt
	{ echo "# Pinned, installable set resolved from requirements/top.txt: regenerate with \`make lock\`"; \
	  echo "# (pip freeze minus the egg-info entries that the ROS wheels carry inside them)."; \
	  $(LOCK_VENV)/bin/python scripts/lock_requirements.py; } > requirements/lock.txt.new
	mv requirements/lock.txt.new requirements/lock.txt
	rm -rf $(LOCK_VENV)

# build: colcon build of all packages in src/ (slipsole_msgs via CMake).
build: $(INSTALL_STAMP)

# -DPython3_EXECUTABLE is the venv's interpreter, so CMake finds the venv's
# Python and NumPy headers (it depends on where the clone is, hence here and
# not in colcon.meta, which holds the static per-package arguments).
$(INSTALL_STAMP): $(VENV_STAMP) $(BUILD_INPUTS)
	@echo "==> colcon build"
	@mkdir -p $(@D) && touch $@.started
	$(ENV_NO_INSTALL) && colcon build $(COLCON_BUILD_ARGS) \
		--cmake-args -DPython3_EXECUTABLE=$(VENV_PY)
	find build install -xtype l -delete  # links left dangling by removed sources
	mv $@.started $@

# test: the linters (make lint), then the test suite against the built workspace.
test: $(INSTALL_STAMP) lint
	$(ENV) && ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST pytest -q $(XDIST) $(TESTS) $(PYTEST_ARGS)

# test-fast: no test that starts processes (system), no long test (slow): under a minute.
test-fast: $(INSTALL_STAMP)
	$(ENV) && ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST pytest -q $(XDIST) \
		-m "not system and not slow" $(TESTS) $(PYTEST_ARGS)

# lint: one ruff configuration (ruff.toml) over the tree, mypy (mypy.ini) on the cores.
lint: $(VENV_STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy $(MYPY_TARGETS)

# demo: the demo run (module slipsole_tools.demo).
demo: $(INSTALL_STAMP)
	$(ENV) && python -m slipsole_tools.demo $(ARGS)

# reproduce: reproduce the reference results (module slipsole_tools.reproduce).
reproduce: $(INSTALL_STAMP)
	$(ENV) && python -m slipsole_tools.reproduce $(ARGS)

# bench: the benchmarks (module slipsole_tools.bench).
bench: $(INSTALL_STAMP)
	$(ENV) && python -m slipsole_tools.bench $(ARGS)

# clean: remove colcon's build/, install/ and log/ (keeps .venv and out/).
clean:
	rm -rf build install log .pytest_cache

# distclean: clean, and remove the venv and generated output too.
distclean: clean
	rm -rf $(VENV) out
