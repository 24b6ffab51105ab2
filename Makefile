# Two commands on a fresh machine: `make demo` and `make test`. Each bootstraps .venv first.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
NATIVE := $(VENV)/.native

.PHONY: bench-table demo test bench lint typecheck venv clean

venv: $(NATIVE)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev,bench]'
	touch $(STAMP)

# The SITL's optional compiled pieces (setup.py, sitl/*/_*.c): rebuilt in place when setup.py or
# a source changes (the editable install built them once; a change to setup.py does not re-run
# the whole install). Without a C compiler the build is skipped and the SITL uses the Python code
# beside each piece (the same results).
$(NATIVE): $(STAMP) setup.py sitl/servo/_firmware.c sitl/physics/_readout.c
	$(BIN)/python setup.py -q build_ext --inplace
	touch $(NATIVE)

demo: $(NATIVE)
	$(BIN)/uamctl demo

test: $(NATIVE)
	$(BIN)/python -m pytest -q

bench: $(NATIVE)
	@for f in benchmarks/[!_]*.py; do case $$f in */profile_*|*/perf_table.py) continue;; esac; \
		echo "# $$f" >&2; $(BIN)/python $$f || exit 1; done

# issue 13's table in one run (each row beside its baseline); profiles: benchmarks/profile_*.py
bench-table: $(NATIVE)
	$(BIN)/python benchmarks/perf_table.py

lint: $(STAMP)
	$(BIN)/ruff check uamctl sitl tests benchmarks

# The packages only ([tool.mypy] files in pyproject.toml).
typecheck: $(STAMP)
	$(BIN)/mypy

clean:
	rm -rf $(VENV) build *.egg-info sitl/servo/_firmware*.so sitl/physics/_readout*.so
