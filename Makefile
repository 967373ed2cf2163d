# tether: two commands for a fresh machine, `make run` and `make test`.
# Every target sets up the virtual environment on first use from the lock file.

VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
PYTEST := $(PY) -m pytest

.PHONY: run demo test spec mutants model-mutants conformance proofs bench soak crash setup clean

setup: $(STAMP)

$(STAMP): requirements.lock pyproject.toml
	@test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.lock
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	@touch $(STAMP)

## run: the daemon on the simulated demo cell, serving the API (and later the display); Ctrl-C stops it
run: $(STAMP)
	$(VENV)/bin/tether run --data .tether

## demo: the reference model on the built-in demo cell (summary, Gantt chart, picture in out/)
demo: $(STAMP)
	$(PY) bench/demo.py --out out

## test: the whole fast suite (what CI runs)
test: $(STAMP)
	$(PYTEST) -q

## spec: TLC on every configuration in spec/models.json; fails on any difference from the record
spec: $(STAMP)
	$(PY) -m tether.verify.tlc spec/models.json

## mutants: each guard of the spec's Next removed or weakened in turn (spec/mutants.json); some configuration must catch each
mutants: $(STAMP)
	$(PY) -m tether.verify.mutants spec/mutants.json

## model-mutants: each rule of the model removed or weakened in turn (verify/model_mutants.json); some check of make test or make conformance must catch each
model-mutants: $(STAMP)
	$(PY) -m tether.verify.model_mutants verify/model_mutants.json

## conformance: the model on the spec's grid against TLC's state graph of every conformance configuration
conformance: $(STAMP)
	$(PY) -m tether.verify.conformance
	$(PY) -m tether.verify.tracecheck

## proofs: z3 proofs of the lemmas the model relies on, each with a wrong twin that must be refuted
proofs: $(STAMP)
	$(PY) proofs/run.py

## soak: random real-coordinate worlds run end to end for SOAK_SECONDS (failing scenarios in soak-failures/)
SOAK_SECONDS ?= 600
soak: $(STAMP)
	$(PY) -m tether.runtime.soak --seconds $(SOAK_SECONDS) --out soak-failures

## crash: kill -9 the daemon at CRASH_POINTS random moments under load; each restart must lose nothing
CRASH_POINTS ?= 50
crash: $(STAMP)
	TETHER_CRASH_POINTS=$(CRASH_POINTS) $(PYTEST) -q -s tests/test_crash_points.py

## bench: benchmarks, tables and plots under bench/results/ (never pass/fail)
bench: $(STAMP)
	@mkdir -p bench/results
	$(PY) bench/kinematics.py
	$(PY) bench/plan.py
	$(PY) bench/schedule.py
	$(PY) bench/displacement.py
	$(PY) bench/long_run.py
	$(PY) bench/cycle.py
	$(PY) bench/journal.py
	$(PY) bench/daemon.py

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis build *.egg-info
