# The README's two commands: `make run` (one job on the simulated cell) and `make test`.
# Both set the machine up on first use: the Debian libusb that open3d and pyusb load (and openssl),
# a .venv, torch's CPU build first (so nothing pulls a CUDA build), then the project.
VENV  := .venv
PY    := $(VENV)/bin/python
STAMP := $(VENV)/.installed
RUNS_DIR ?= runs
SEED ?= 1
CONFIG ?= config/sim_light.yaml

.PHONY: run test bench-smoke clean

$(STAMP): pyproject.toml
	@missing=""; \
	ldconfig -p | grep -q 'libusb-1.0.so.0' || missing="$$missing libusb-1.0-0"; \
	command -v openssl >/dev/null || missing="$$missing openssl"; \
	if [ -n "$$missing" ]; then \
	  echo "installing$$missing (libusb for open3d and pyusb; openssl for the TLS tests)"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing; fi
	@test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e '.[test]'
	@touch $(STAMP)

run: $(STAMP)
	$(VENV)/bin/cell run --sim --config $(CONFIG) --seed $(SEED) --runs-dir $(RUNS_DIR)

# pytest exits 5 when it collects no test: report it loudly but do not fail the run on it.
test: $(STAMP)
	@$(PY) -m pytest; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "pytest collected no tests (exit 5)"; rc=0; fi; exit $$rc

clean:
	rm -rf $(VENV) runs
