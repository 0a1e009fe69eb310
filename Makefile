# NeuroPod, open. Every target creates .venv and installs the pinned dependencies
# (requirements.txt, from PyPI) when they are missing; nothing else is needed.
PYTHON ?= python3
VENV   := .venv
VPY    := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
# sPyNNaker's own environment (its exact pins of six SpiNNaker packages and their
# dependencies stay out of .venv); used by make test and by a user's dry run.
SPVENV  := .venv-spinnaker
SPSTAMP := $(SPVENV)/.installed
JOBS   ?= 2
# pip's own lines ("Collecting ...", "Downloading ...", "Installing collected packages")
# show the install's progress; those about packages already there are left out.
SHELL  := /bin/bash
PIP_PROGRESS := 2>&1 | grep --line-buffered -v -e "^Requirement already satisfied" -e "is ignored: it is neither a file nor a directory" ; test $${PIPESTATUS[0]} -eq 0

.PHONY: all venv spinnaker-venv test lint report sim snn spinnaker bench bitstream program baseline regress clean help
all: test

help:
	@echo "make sim     - the full-system co-simulation: build/sim/ (SIM_ARGS=... for options,"
	@echo "               e.g. SIM_ARGS=--fast: the top at 4.8 MHz, faster than robot real time)"
	@echo "make test    - every test (cocotb under Verilator, the SNN, the co-simulation)"
	@echo "make lint    - verilator --lint-only -Wall on the generated Verilog"
	@echo "make report  - build/report/{latency.json,resources.json,modules.md,timing.json,faults.json}"
	@echo "make snn     - build/snn/: spikes, summary and rasters of the spiking CPG"
	@echo "make spinnaker - build/spinnaker/: the sPyNNaker application for a real board, and its cfg"
	@echo "make spinnaker-venv - $(SPVENV): sPyNNaker 1!7.4.1 (pinned) for dry runs and make test"
	@echo "make bench   - build/bench/: speed of the SNN, and of the co-simulation against plain"
	@echo "               C++ loops of the same top (interleaved rounds, CPU time, several minutes);"
	@echo "               then the fault campaign: 10,000 single faults, build/report/faults.json"
	@echo "make bitstream - constraints, synthesis and checks; top.bit when openXC7 is installed"
	@echo "make program CABLE=... - load top.bit with openFPGALoader"
	@echo "make regress - make report, then compare with baseline.json (fails on a regression)"
	@echo "make baseline - rewrite baseline.json from the current report"
	@echo "make clean   - remove build/ (keeps .venv and $(SPVENV))"

$(STAMP): requirements.txt pyproject.toml
	@test -x $(VPY) || { echo "[setup] creating $(VENV)"; $(PYTHON) -m venv $(VENV); }
	@echo "[setup] installing the pinned packages of requirements.txt into $(VENV) from PyPI"
	@echo "[setup]   (about 640 MB installed; a few minutes on a fresh machine, seconds when present)"
	@$(VPY) -m pip install --disable-pip-version-check -r requirements.txt $(PIP_PROGRESS)
	@echo "[setup] installing this project into $(VENV) (editable: pip install -e .)"
	@$(VPY) -m pip install --disable-pip-version-check -q --no-deps --no-build-isolation -e . $(PIP_PROGRESS)
	@echo "[setup] $(VENV) is ready"
	@touch $@

venv: $(STAMP)

$(SPSTAMP): requirements-spinnaker.txt
	@test -x $(SPVENV)/bin/python || { echo "[setup] creating $(SPVENV)"; $(PYTHON) -m venv $(SPVENV); }
	@echo "[setup] installing sPyNNaker 1!7.4.1 and its pinned packages into $(SPVENV) from PyPI"
	@echo "[setup]   (about 400 MB installed; a minute or two on a fresh machine)"
	@$(SPVENV)/bin/python -m pip install --disable-pip-version-check -r requirements-spinnaker.txt $(PIP_PROGRESS)
	@echo "[setup] $(SPVENV) is ready"
	@touch $@

spinnaker-venv: $(SPSTAMP)

# pytest's own script (not `python -m pytest`, which would put the repository's folders on
# sys.path beside the installed package).
test: $(STAMP) $(SPSTAMP)
	$(VENV)/bin/pytest -n $(JOBS) -q

lint: $(STAMP)
	$(VPY) -m npod.flow.lint

# The tests marked `report` measure the delays (build/report/latency/) and the link's
# throughput; then the report collects them and synthesises every block.
report: $(STAMP)
	$(VENV)/bin/pytest -n $(JOBS) -q -p no:cacheprovider -m report
	$(VPY) -m npod.flow.report

# `exec`: the recipe's process is the command itself, so make's "Error N" line carries
# the command's own exit code and Ctrl-C reaches it directly (its outputs are staged and
# left whole). make itself always exits 2 on a failed recipe (GNU make has no way to exit
# with another code): scripts that need the code call the module directly, as .ci/run does.
sim: $(STAMP)
	exec $(VPY) -m npod.sim $(SIM_ARGS)

snn: $(STAMP)
	$(VPY) -m npod.snn

spinnaker: $(STAMP)
	$(VPY) -m npod.spinnaker

# The long fault campaign (issue 10): 10,000 single faults on the whole top, a progress
# line every 500; writes build/report/faults.json (FAULTS=, FAULT_SEED= to change it).
FAULTS ?= 10000
FAULT_SEED ?= 1
bench: $(STAMP)
	$(VPY) -m npod.snn.benchmark
	$(VPY) -m npod.sim.benchmark
	$(VPY) -m npod.testbench.faults --faults $(FAULTS) --seed $(FAULT_SEED)

bitstream: $(STAMP)
	exec $(VPY) -m npod.flow.bitstream

program: $(STAMP)
	exec $(VPY) -m npod.flow.bitstream program $(if $(CABLE),--cable $(CABLE))

baseline: report
	$(VPY) -m npod.flow.baseline write

regress: report
	$(VPY) -m npod.flow.baseline check

clean:
	rm -rf build .pytest_cache
