# k2gen: every target is a thin call of `python -m k2gen ...` inside .venv.
# The first use creates .venv and installs k2gen with its test extras (pip), and the
# Debian tools a target needs (apt-get, as root or through sudo).

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
SUDO := $(shell [ "$$(id -u)" -eq 0 ] || echo sudo)
# command:Debian package, installed when the command is missing
DEBIAN_TOOLS := gcc:gcc valgrind:valgrind clang:clang arm-none-eabi-gcc:gcc-arm-none-eabi \
	qemu-system-arm:qemu-system-arm cppcheck:cppcheck gdb-multiarch:gdb-multiarch \
	powerpc-linux-gnu-gcc:gcc-powerpc-linux-gnu qemu-ppc:qemu-user
NEWLIB := /usr/lib/arm-none-eabi/newlib
# the C library the static PowerPC self-tests link (not pulled in without recommends)
PPC_LIBC := /usr/powerpc-linux-gnu/include
GENERATED_INPUTS := $(shell find k2gen templates -name '*.py' -o -name '*.jinja') pyproject.toml

.PHONY: venv tools codegen codegen-check build sil-test test check bench ecu study cmpc-validation \
	qp-bench alqr-check identification mmpc campaign campaign-doc robustness hydraulics readme lint clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# compilers, valgrind (instruction counts), the Cortex-M toolchain, QEMU, cppcheck, gdb (the
# calibration write through the A2L address on the emulated ECU) and the big-endian PowerPC
# toolchain with qemu-user (the self-tests on PowerPC) come from Debian's packages
tools:
	@missing=""; for pair in $(DEBIAN_TOOLS); do \
		command -v $${pair%%:*} >/dev/null || missing="$$missing $${pair#*:}"; done; \
	[ -d $(NEWLIB) ] || missing="$$missing libnewlib-arm-none-eabi"; \
	[ -d $(PPC_LIBC) ] || missing="$$missing libc6-dev-powerpc-cross"; \
	if [ -n "$$missing" ]; then \
		echo "installing$$missing"; \
		$(SUDO) apt-get update -q && DEBIAN_FRONTEND=noninteractive \
			$(SUDO) apt-get install -y -q --no-install-recommends $$missing; \
	fi

codegen: $(STAMP)
	$(PY) -m k2gen codegen

codegen-check: $(STAMP)
	$(PY) -m k2gen codegen-check

# regenerate only when a generator source is newer than the committed output
generated/MANIFEST.json: $(GENERATED_INPUTS) | $(STAMP)
	$(PY) -m k2gen codegen
	@touch $@

build: generated/MANIFEST.json tools
	$(PY) -m k2gen build

sil-test: build
	$(PY) -m k2gen sil --out out/sil

# ruff, and the layer contracts of pyproject.toml (docs/architecture.md §4)
lint: $(STAMP)
	$(VENV)/bin/ruff check k2gen tests
	$(VENV)/bin/lint-imports

# Two tiers (pytest marker `slow`). make test: every layer's verdict, the heavy sweeps sampled
# (one controller per architecture and real type, a few hundred campaign plants, MISRA on
# one controller). make check: everything (the full ECU gate, MISRA on every controller, the
# thousands-plant campaigns); SLOW_ONLY=1 runs only what make test leaves out (CI runs make
# test first). Tests run in parallel, one file per worker at a time (pytest-xdist).
WORKERS ?= auto
PYTEST := $(PY) -m pytest -q -n $(WORKERS) --dist loadfile
SLOW_ONLY ?=

test: $(STAMP) tools lint
	$(PYTEST) -m "not slow" tests --doctest-modules k2gen

check: $(STAMP) tools lint
	$(PYTEST) $(if $(SLOW_ONLY),-m slow) tests --doctest-modules k2gen

ecu: build
	$(PY) -m k2gen ecu --out docs/ecu-report.md

study: build
	$(PY) -m k2gen study --out docs/estimators.md --img docs/img

cmpc-validation: build
	$(PY) -m k2gen cmpc-validation --out docs/cmpc.md

identification: $(STAMP)
	$(PY) -m k2gen identification --out docs/identification.md --img docs/img

# about two minutes on 2 cores: k2_ampc and k2_cmpc over 4000 envelope plants x 3 levels
campaign: build
	$(PY) -m k2gen campaign --controllers k2_ampc,k2_cmpc --samples 4000 --seed 1 \
		--out out/campaign

campaign-doc: build
	$(PY) -m k2gen campaign-doc --out docs/campaign.md --img docs/img

# docs/robustness.md: 10,000 envelope plants x 3 levels per shipped controller, the corners
robustness: build
	$(PY) -m k2gen robustness --out docs/robustness.md --img docs/img

mmpc: $(STAMP)
	$(PY) -m k2gen mmpc --out docs/mmpc.md --img docs/img

alqr-check: build
	$(PY) -m k2gen alqr-check --out docs/alqr.md

qp-bench: build
	$(PY) -m k2gen qp-bench --out docs/qp-bench.md

bench: build
	$(PY) -m k2gen bench --out docs/bench.md

# docs/hydraulics.md: every shipped controller on the clutch's own hydraulics (about 15 min on 2 cores)
hydraulics: build
	$(PY) -m k2gen hydraulics --out docs/hydraulics.md

# the README's table of controllers, from the catalogue and the measured pages
readme: $(STAMP)
	$(PY) -m k2gen readme --out README.md

clean:
	rm -rf build out .pytest_cache .ruff_cache
