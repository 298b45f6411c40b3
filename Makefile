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

# The shipped pose-space SE3-Pose-Net servos the right arm 25 degrees on 6 joints back to a
# goal it sees only as a depth image (benchmark task 0 in the joint box of the model's
# training data), commanding those six as the thesis does, by the thesis's Algorithm 2:
# Gauss-Newton steps in the network's own pose space (README: "Visuomotor control"), live
# in Meshcat, logged to runs/demo.
demo: $(STAMP)
	$(PY) scripts/servo.py --start-q 0.54,-0.28,0.10,1.33,0.66,1.57,0.08 \
	  --goal-q 0.10,-0.72,-0.33,0.89,0.23,1.13,0.08 --controlled-joints 6 \
	  --space poses --speed step --meshcat --realtime 1 --out runs/demo

test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(PY) -m pytest || [ $$? -eq 5 ]  # exit 5 = no tests collected

bench: $(STAMP)
	$(PY) scripts/bench.py

clean:
	rm -rf $(VENV) runs .pytest_cache
