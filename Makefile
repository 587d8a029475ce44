# glider-replay: every target depends on the project's virtual environment.
PYTHON_SYS ?= python3.11
VENV       := .venv
PY         := $(VENV)/bin/python
STAMP      := $(VENV)/.installed
CATALOG    ?= catalog/deployments
OUT        ?= out
DEPLOYMENT ?=
MISSIONS   ?=
SCHEDULER  ?=
MISSION    ?=

RUN_ARGS := $(if $(DEPLOYMENT),$(CATALOG)/$(DEPLOYMENT).toml,$(CATALOG)) --out $(OUT) \
            $(if $(MISSIONS),--mission $(MISSIONS)) $(if $(SCHEDULER),--scheduler $(SCHEDULER))

.PHONY: install browser mesa all test bench verify view screenshot clean

install: $(STAMP) browser

## browser: Debian's chromium, in which the tests render the HTML report (apt-get, as root)
browser:
	@command -v chromium >/dev/null || { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null && \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; } || \
	  echo "WARNING: chromium is not installed and could not be (needs apt-get as root): the HTML report tests will be SKIPPED"

$(STAMP): pyproject.toml requirements.lock
	$(PYTHON_SYS) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c requirements.lock -e '.[test]'
	touch $(STAMP)

## all: run every stage on every deployment of the catalog (the synthetic demo on a fresh clone)
all: $(STAMP)
	$(PY) -m pipeline run $(RUN_ARGS)

## test: the test suite (pytest)
test: $(STAMP) browser
	$(PY) -m pytest -q

## bench: the benchmarks the issues ask for, baseline and ours in one run
bench: $(STAMP)
	$(PY) -m bench

## verify: rerun rrd verify and rerun mcap check --full on every replay file written
verify: $(STAMP)
	$(PY) -m pipeline verify $(OUT)

## view: open the Rerun viewer on one mission's replay (MISSION=name [DEPLOYMENT=name])
view: $(STAMP)
	$(PY) -m pipeline view $(OUT) $(if $(DEPLOYMENT),--deployment $(DEPLOYMENT)) $(if $(MISSION),--mission $(MISSION))

## mesa: Debian's mesa-vulkan-drivers (a software Vulkan), with which the Rerun viewer renders headless
mesa:
	@ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1 || { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null && \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq mesa-vulkan-drivers >/dev/null; } || \
	  echo "WARNING: mesa-vulkan-drivers is not installed and could not be (needs apt-get as root): the headless viewer cannot render"

## screenshot: render one mission headless with the Rerun viewer into docs/replay.png
screenshot: $(STAMP) mesa
	$(PY) -m pipeline view $(OUT) $(if $(DEPLOYMENT),--deployment $(DEPLOYMENT)) $(if $(MISSION),--mission $(MISSION)) --screenshot docs/replay.png

clean:
	rm -rf $(OUT) build
