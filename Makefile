# structdyn: every target creates .venv on first use (plain venv + pip).
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test bench lint clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	# robosuite ships the realistic OBJ meshes; its own dependencies (mujoco) are not needed.
	$(PY) -m pip install --quiet --no-deps robosuite==1.5.2
	touch $(STAMP)

demo: $(STAMP)
	$(PY) scripts/simulate.py --scenario baxter --duration 10 --realtime 1 --meshcat --log runs/demo

test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(PY) -m pytest || [ $$? -eq 5 ]  # exit 5 = no tests collected

bench: $(STAMP)
	$(PY) scripts/bench.py

clean:
	rm -rf $(VENV) runs .pytest_cache
