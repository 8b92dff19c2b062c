# Winter accident reconstruction workbook. Needs only Python 3.11 and make.
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
KERNEL := winter-recon
STAMP  := $(VENV)/.installed

.PHONY: install report report-fast campaign test test-fast lint unit unit-fast notebooks-check bench lab refresh clean

install: $(STAMP)

# The venv, the pinned packages and the workbook's kernel registered inside the venv.
$(STAMP): environment.txt pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r environment.txt
	$(BIN)/python -m ipykernel install --sys-prefix --name $(KERNEL) --display-name "Python 3.11 ($(KERNEL))"
	$(BIN)/python -c "import matplotlib.pyplot"  # build the font cache now, not inside a checked cell
	touch $(STAMP)

# Every numbered notebook through papermill, then reports/index.html.
report: install
	$(BIN)/python -m lib report

report-fast: install
	$(BIN)/python -m lib report --fast

# The full campaign, every scenario at the run counts of lib/targets.py, stored under reports/
# (its runs as CSV, its summary as JSON), its runs also under .workbook-cache where the report's
# notebook 08 reads them. SCHEDULER=tcp://host:port runs it on a Dask cluster.
SCHEDULER    ?=
CAMPAIGN_DIR := reports/campaign
campaign: install
	mkdir -p $(CAMPAIGN_DIR)
	$(BIN)/python -m lib campaign --json --force --out $(CAMPAIGN_DIR)/runs.csv $(if $(SCHEDULER),--scheduler $(SCHEDULER)) > $(CAMPAIGN_DIR)/summary.json.part
	mv $(CAMPAIGN_DIR)/summary.json.part $(CAMPAIGN_DIR)/summary.json

lint: install
	$(BIN)/ruff check lib tests notebooks
	$(BIN)/ruff format --check lib tests notebooks

# pytest collects tests/ and the doctests of lib/ (pyproject.toml).
unit: install
	$(BIN)/python -m pytest -q

unit-fast: install
	$(BIN)/python -m pytest -q -m "not slow"

notebooks-check: install
	$(BIN)/python -m pytest -q --nbval notebooks --nbval-current-env --nbval-sanitize-with notebooks/nbval_sanitize.cfg

bench: install
	$(BIN)/python -m lib bench --quick

test: lint unit notebooks-check bench

# Everyday work: lint and every test not marked slow (no notebooks, no browser, no bench).
test-fast: lint unit-fast

# JupyterLab with the workbook's kernel selected for every notebook. LAB_ARGS goes to jupyter lab
# (e.g. LAB_ARGS="--no-browser --ip=0.0.0.0 --port=8890" on a remote machine); as root (containers,
# VMs) --allow-root is added, since JupyterLab refuses to start as root without it.
# DATA=path opens the explorer (09) and the case report (10) on your own accident table: the
# notebooks' data_path = None reads $WINTER_RECON_DATA (an absolute path, so it means the same
# file from notebooks/ as from here).
LAB_ARGS   ?=
DATA       ?=
ALLOW_ROOT ?= $(if $(filter 0,$(shell id -u)),--allow-root)
LAB_ENV    := $(if $(DATA),WINTER_RECON_DATA=$(abspath $(DATA)))
lab: install
	$(LAB_ENV) $(BIN)/jupyter lab --notebook-dir=notebooks --MappingKernelManager.default_kernel_name=$(KERNEL) $(ALLOW_ROOT) $(LAB_ARGS)

# Re-execute every notebook in place with its stored (fast) parameters and keep
# text outputs only (the stored-output policy: README, "Stored notebook outputs").
refresh: install
	$(BIN)/python -m lib refresh

clean:
	rm -rf reports .reports-build-* .reports-failed .reports-old .numba-cache .workbook-cache
	find lib -name '*.nbi' -delete -o -name '*.nbc' -delete
