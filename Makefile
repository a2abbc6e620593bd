# The two commands of README.md:  make run  |  make test
# Everything lives in .venv/ at the repo root; every step is skipped when its inputs did not change.
SHELL := /bin/bash
PYTHON ?= python3
VENV := $(CURDIR)/.venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip --disable-pip-version-check -q
BUILD := $(CURDIR)/build/msgs
MSG_SRC := $(wildcard msg_defs/msg/*.msg) msg_defs/CMakeLists.txt msg_defs/package.xml
RUN_ARGS ?=
TEST_ARGS ?=

.PHONY: setup run test lint bench reproduce lock clean check-tools

setup: check-tools $(VENV)/.stamp-uav_dmpc

check-tools:
	@missing=""; for t in cmake make cc c++ $(PYTHON); do command -v $$t >/dev/null 2>&1 || missing="$$missing $$t"; done; \
	if [ -n "$$missing" ]; then echo "make setup: missing system tools:$$missing (Debian: apt-get install cmake build-essential python3-venv)" >&2; exit 1; fi; \
	$(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 10))' || { echo "make setup: $(PYTHON) must be Python >= 3.10" >&2; exit 1; }

$(VENV)/bin/python:
	$(PYTHON) -m venv $(VENV) || { echo "make setup: '$(PYTHON) -m venv' failed (Debian: apt-get install python3-venv)" >&2; exit 1; }

$(VENV)/.stamp-requirements: requirements.txt | $(VENV)/bin/python
	$(PIP) install -r requirements.txt
	touch $@

$(VENV)/.stamp-msgs: $(VENV)/.stamp-requirements $(MSG_SRC)
	@mkdir -p $(BUILD)
	cd $(BUILD) && AMENT_PREFIX_PATH=$(VENV) CMAKE_PREFIX_PATH=$(VENV) PATH=$(VENV)/bin:$$PATH \
	  cmake $(CURDIR)/msg_defs -DCMAKE_INSTALL_PREFIX=$(VENV) -DPython3_EXECUTABLE=$(PY) -DBUILD_TESTING=OFF > cmake.log 2>&1 \
	  || { cat cmake.log; echo "make setup: cmake configure of msg_defs failed (log above)" >&2; exit 1; }
	cd $(BUILD) && AMENT_PREFIX_PATH=$(VENV) CMAKE_PREFIX_PATH=$(VENV) PATH=$(VENV)/bin:$$PATH \
	  $(MAKE) -j2 install > build.log 2>&1 \
	  || { tail -50 build.log; echo "make setup: building msg_defs failed (log above)" >&2; exit 1; }
	env -i HOME="$$HOME" PATH=/usr/bin:/bin $(PY) -c 'import uav_dmpc_msgs.msg' \
	  || { echo "make setup: uav_dmpc_msgs was built but does not import" >&2; exit 1; }
	touch $@

$(VENV)/.stamp-uav_dmpc: $(VENV)/.stamp-msgs setup.py setup.cfg package.xml uav_dmpc/tools.py
	$(PIP) install --no-deps --no-build-isolation -e .
	touch $@

run: setup
	$(PY) -m uav_dmpc.bringup config/paper.yaml $(RUN_ARGS)

test: setup
	$(PY) -m pytest $(TEST_ARGS); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make test: pytest collected no tests" >&2; exit 1; fi; exit $$rc

lint: setup   # also part of `make test` (test/test_lint.py)
	$(VENV)/bin/ruff check . && $(VENV)/bin/mypy

bench: setup
	$(PY) bench/solver_backends.py
	$(PY) bench/distributed_run.py
	$(PY) bench/faults.py
	$(PY) bench/message_loss.py
	$(PY) bench/robustness.py
	$(PY) bench/campaign_workers.py
	$(PY) bench/engage.py

reproduce: setup
	$(PY) -m uav_dmpc.reproduce

lock: | $(VENV)/bin/python
	$(PIP) install -r requirements.in && $(PIP) freeze --exclude-editable > requirements.lock.tmp && echo "review requirements.lock.tmp, then replace requirements.txt"

clean:
	rm -rf build $(VENV) *.egg-info
