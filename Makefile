# The two quick-start commands: `make demo` and `make test`. Each does all the set-up it needs.
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
OUT    ?= out/demo

.PHONY: demo test lint setup bench clean

$(STAMP): pyproject.toml scripts/setup.sh package-lock.json
	bash scripts/setup.sh
	touch $(STAMP)

setup: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/showroom demo -o $(OUT)

test: $(STAMP)
	$(PY) -m pytest -q -ra

# The same checks tests/test_habits.py makes inside `make test`: ruff (lint) and mypy (the package).
lint: $(STAMP)
	$(PY) -m ruff check showroom tests benchmarks scripts
	$(PY) -m mypy

# Each benchmark writes benchmarks/results/NAME.json; the figures of the README and docs/guide.md are then checked.
bench: $(STAMP)
	for b in benchmarks/bench_*.py; do $(PY) $$b || exit 1; done
	$(PY) scripts/readme_tables.py

clean:
	rm -rf $(VENV) out .pytest_cache .mypy_cache .ruff_cache node_modules
