# Two entry points on a fresh machine: `make run` (the main job) and `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	@# MAVProxy for the review test of a MAVProxy tlog; without its GUI dependencies (vtk,
	@# opencv: ~850 MB), which its daemon mode does not use
	$(BIN)/pip install --quiet --no-deps MAVProxy==1.8.75
	$(BIN)/pip install --quiet pynmeagps defusedxml pyserial
	touch $(STAMP)

.PHONY: install run reproduce test bench
install: $(STAMP)

# the main job: the default scenario (fake c172p) flown by every lateral law, companion and
# fake vehicle as two processes over loopback UDP; runs/default/<law>/ and compare.json
run: $(STAMP)
	$(BIN)/mission fly --compare nominal,mrac,cmrac,ir_mrac --out runs/default

reproduce: $(STAMP)
	$(BIN)/mission reproduce --out runs/reproduce

test: $(STAMP)
	@# the review's browser test renders a report in Debian's Chromium (CI: root installs it)
	bash scripts/install-chromium.sh || echo "chromium not installed: the browser test skips"
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python -m pytest bench -q --benchmark-enable --benchmark-only
