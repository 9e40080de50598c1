# PA10-7C ROS 2 suite. Two commands do everything on a fresh machine:
#   make demo   set up (venv, pinned dependencies, colcon build), then run the main job
#   make test   the same set-up, then every test (unit tests of each package + integration tests)

SHELL := /bin/bash
PYTHON ?= python3
VENV ?= .venv
WITH_ENV := VENV=$(abspath $(VENV)) scripts/with_env.sh
STAMP := $(VENV)/.pa10-installed
PACKAGES := pa10_msgs_py pa10_kinematics pa10_dynamics pa10_driver pa10_teleop
SOURCES := $(shell find $(PACKAGES) -name package.xml -o -name setup.py -o -name setup.cfg -o -name CMakeLists.txt -o -name '*.msg' -o -name '*.srv' -o -name '*.cmake' -o -name '*.yaml' | grep -v /test/) $(wildcard pa10_msgs_py/pa10_msgs_py/*.py)
PYTEST_ARGS ?=

.PHONY: setup build demo test test-loaded unit integration lint bench experiments clean

setup: $(STAMP)

$(STAMP): requirements/requirements.txt requirements/constraints.txt
	test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install -q --disable-pip-version-check 'pip<25'
	$(VENV)/bin/python -m pip install -q --disable-pip-version-check -r requirements/requirements.txt -c requirements/constraints.txt
	touch $@

build: install/.pa10-built

install/.pa10-built: $(STAMP) $(SOURCES) colcon.meta
	$(WITH_ENV) colcon --log-base log build --symlink-install --metas colcon.meta --event-handlers console_cohesion- status- \
		--base-paths $(PACKAGES)
	touch $@

demo: build
	$(WITH_ENV) python scripts/demo.py

# The summary line is printed again last: the ruckig binding (nanobind) reports "leaked instances"
# at interpreter exit, after pytest's own summary.
test: build
	@mkdir -p log
	set -o pipefail; $(WITH_ENV) python -P -m pytest $(PYTEST_ARGS) 2>&1 | tee log/pytest.log; status=$$?; \
		echo; grep -E '^=+ .*(passed|failed|error|no tests ran).* =+$$' log/pytest.log | tail -n 1; exit $$status

# The same tests while a busy loop occupies one of the cores.
test-loaded: build
	scripts/under_load.sh $(MAKE) test PYTEST_ARGS="$(PYTEST_ARGS)"

unit: build
	$(WITH_ENV) python -P -m pytest -m 'not integration' $(PYTEST_ARGS)

integration: build
	$(WITH_ENV) python -P -m pytest -m integration $(PYTEST_ARGS)

lint: setup
	$(VENV)/bin/ruff check .

bench: build
	$(WITH_ENV) python -P scripts/run_sequence.py bench ik dynamics servo driver arcnet bag teleop

experiments: build
	$(WITH_ENV) python -P scripts/run_sequence.py experiments e1_ik e1_sim e2_teleop e3_servo e4_dynamics

clean:
	rm -rf build install log
