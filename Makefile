# tether: two commands for a fresh machine, `make run` and `make test`.
# Every target sets up the virtual environment on first use from the lock file.

VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
PYTEST := $(PY) -m pytest

.PHONY: test bench setup clean

setup: $(STAMP)

$(STAMP): requirements.lock pyproject.toml
	@test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.lock
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	@touch $(STAMP)

## test: the whole fast suite (what CI runs)
test: $(STAMP)
	$(PYTEST) -q

## bench: benchmarks, tables and plots under bench/results/ (never pass/fail)
bench: $(STAMP)
	@mkdir -p bench/results
	$(PY) bench/kinematics.py
	$(PY) bench/plan.py

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis build *.egg-info
