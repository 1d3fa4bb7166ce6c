# Two entry points on a fresh machine: `make run` (the main job) and `make test`.
# Every install comes from a lock: .venv from uv.lock (all extras: base, sim, ground, test),
# .venv-mavproxy from mavproxy.lock. `make lock` refreshes both.
PY ?= python3
UV_VERSION := 0.13.15
MAVPROXY_VERSION := 1.8.75
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
KERNELS_STAMP := $(VENV)/.kernels-cached
MAVPROXY_VENV := .venv-mavproxy
MAVPROXY_STAMP := $(MAVPROXY_VENV)/.installed
UV := .venv-uv/bin/uv
UV_STAMP := .venv-uv/.installed-$(UV_VERSION)
export UV_PROJECT_ENVIRONMENT := $(VENV)

.PHONY: install lock run reproduce test bench
install: $(KERNELS_STAMP) $(MAVPROXY_STAMP)

# uv itself, pinned, in an environment of its own (installed by Python's bundled pip)
$(UV_STAMP):
	rm -rf .venv-uv
	$(PY) -m venv .venv-uv
	.venv-uv/bin/pip install --quiet --disable-pip-version-check uv==$(UV_VERSION)
	touch $(UV_STAMP)

# Each environment is made anew when its lock changes, so that it holds exactly the lock (and
# the pip of `python -m venv`, kept for `pip check`: hence --inexact). --locked stops with
# uv's message if pyproject.toml changed without `make lock`. Bytecode is compiled at install:
# with PYTHONDONTWRITEBYTECODE set (as on this machine) every process would otherwise compile
# pymavlink's dialect and numba from source at each start (1-2 s of a companion's start-up).
$(STAMP): pyproject.toml uv.lock | $(UV_STAMP)
	rm -rf $(VENV)
	$(PY) -m venv $(VENV)
	$(UV) sync --locked --all-extras --inexact --compile-bytecode --quiet
	touch $(STAMP)

# the control kernels compiled once into numba's on-disk cache (python -m companion.warm), so
# that no flight or test waits for the compiler; again whenever a kernel's source changes
$(KERNELS_STAMP): $(STAMP) $(wildcard companion/control/kernels/*.py)
	$(BIN)/python -m companion.warm
	touch $(KERNELS_STAMP)

# MAVProxy (a real router and tlog writer for the tests) with its whole dependency set
# (vtk, opencv: 1 GB), apart, so that neither environment has a broken requirement
$(MAVPROXY_STAMP): mavproxy.lock | $(UV_STAMP)
	rm -rf $(MAVPROXY_VENV)
	$(PY) -m venv $(MAVPROXY_VENV)
	$(UV) pip install --quiet --compile-bytecode --python $(MAVPROXY_VENV)/bin/python --require-hashes \
	  -r mavproxy.lock
	touch $(MAVPROXY_STAMP)

# the newest versions the lower bounds in pyproject.toml allow, for every platform
lock: $(UV_STAMP)
	$(UV) lock --upgrade
	echo "MAVProxy==$(MAVPROXY_VERSION)" | $(UV) pip compile - --universal --python-version 3.11 \
	  --generate-hashes --upgrade --quiet --custom-compile-command "make lock" -o mavproxy.lock

# the main job: the default scenario (fake c172p) flown by every lateral law, companion and
# fake vehicle as two processes over loopback UDP; runs/default/<law>/ and compare.json
run: $(KERNELS_STAMP)
	$(BIN)/mission fly --compare nominal,mrac,cmrac,ir_mrac --out runs/default

reproduce: $(KERNELS_STAMP)
	$(BIN)/mission reproduce --out runs/reproduce

test: $(KERNELS_STAMP) $(MAVPROXY_STAMP)
	@# the review's browser test renders a report in Debian's Chromium (CI: root installs it)
	bash scripts/install-chromium.sh || echo "chromium not installed: the browser test skips"
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python -m pytest bench -q --benchmark-enable --benchmark-only
