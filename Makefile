# `make demo` sets everything up (the venv, the system libraries) and runs the demo;
# `make test` runs the test suite. Both make .venv themselves.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# Debian packages: Open3D's libusb, and venv/ensurepip for a bare python3.
APT_LIBUSB := libusb-1.0-0
APT_VENV := python3-venv

.PHONY: demo test lint bench clean syslibs

define apt_install
	if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
		echo "installing the system package $(1) with apt-get ($(2))"; \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(1) >/dev/null; \
	else \
		echo "error: $(2); install the system package $(1) (Debian: sudo apt-get install $(1))"; exit 1; \
	fi
endef

syslibs:
	@test -n "$(PYTHON)" || { echo "error: no python3.11 or python3 on the PATH; install Python 3.11"; exit 1; }
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 11))' || { echo "error: $(PYTHON) is older than 3.11; run make PYTHON=/path/to/python3.11"; exit 1; }
	@test -x $(PY) || $(PYTHON) -c 'import ensurepip, venv' 2>/dev/null || { $(call apt_install,$(APT_VENV),$(PYTHON) cannot make a venv); }
	@ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0' || { $(call apt_install,$(APT_LIBUSB),Open3D needs libusb-1.0); }

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

demo: syslibs $(STAMP)
	$(VENV)/bin/hulidar demo --out demo-out

test: syslibs $(STAMP)
	@$(PY) -m pytest; rc=$$?; if [ $$rc -eq 5 ]; then echo "no tests were collected"; exit 0; fi; exit $$rc

lint: $(STAMP)
	$(VENV)/bin/ruff check slam drivers tools tests
	$(VENV)/bin/ruff format --check slam drivers tools tests

bench: $(STAMP)
	@for b in tools/bench_*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) demo-out
