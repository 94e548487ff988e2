# i24 workspace.  A newcomer needs two commands: `make demo` and `make test`.
# Both run `make setup` first, which installs whatever is missing and is a no-op otherwise.

PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip --disable-pip-version-check -q
STAMP  := $(VENV)/.i24-deps
PKGS   := i24_msgs_py i24_calib i24_detect i24_track i24_i24v i24_redact i24_sim i24_deploy i24_web
SETUPS := $(foreach p,$(PKGS),src/$(p)/setup.py)
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.PHONY: setup interfaces browser test test-stress demo bench lint clean

setup: $(STAMP) interfaces

$(VENV)/bin/python:
	$(PYTHON) -m venv $(VENV)

$(STAMP): requirements.txt requirements-nodeps.txt $(SETUPS) | $(VENV)/bin/python
	$(PIP) install --upgrade pip
	$(PIP) install -r requirements.txt
	$(PIP) install --no-deps -r requirements-nodeps.txt
	$(PIP) install --no-deps $(foreach p,$(PKGS),-e src/$(p))
	touch $@

interfaces: $(STAMP)
	@$(PY) tools/build_interfaces.py

# Debian's Chromium and ChromeDriver for i24-web's browser tests (as root with apt-get;
# elsewhere, or when the install fails, those tests skip and say why).
browser:
	@if [ ! -x /usr/bin/chromedriver ] && command -v apt-get >/dev/null && [ "$$(id -u)" = 0 ]; then \
	  echo "installing Debian's chromium and chromium-driver (browser tests)"; \
	  apt-get install -y -q chromium chromium-driver >/dev/null 2>&1 || \
	  { apt-get update -q >/dev/null 2>&1 && \
	    apt-get install -y -q chromium chromium-driver >/dev/null 2>&1; } || \
	  echo "make: chromium could not be installed; the browser tests will skip"; fi

test: setup browser
	$(PY) -m pytest

# The ROS (process graph, timing-sensitive) tests beside a CPU hog on one core, as on a
# loaded CI machine.  STRESS_ARGS: more pytest arguments (e.g. STRESS_ARGS= for every test).
STRESS_ARGS ?= -m ros
test-stress: setup
	@$(PY) tools/cpu_hog.py --seconds 3600 & hog=$$!; \
	$(PY) -m pytest $(STRESS_ARGS); rc=$$?; kill $$hog 2>/dev/null; wait $$hog 2>/dev/null; \
	exit $$rc

demo: setup
	$(PY) tools/demo.py

bench: setup
	$(PY) bench/bench_messages.py

lint: setup
	$(PY) -m ruff check src tests bench tools
	$(PY) -m mypy

clean:
	rm -rf build bags/demo_* .pytest_cache
