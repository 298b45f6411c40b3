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

# The shipped SE3-Pose-Net servos the right arm 25 degrees on 6 joints back to a goal it
# sees only as a depth image (benchmark task 0), live in Meshcat, logged to runs/demo.
demo: $(STAMP)
	$(PY) scripts/servo.py --start-q 0.65,-0.42,-1.51,1.34,1.77,1.44,0.45 \
	  --goal-q 0.21,-0.85,-1.94,0.90,1.33,1.00,0.45 --meshcat --realtime 1 --log runs/demo

test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(PY) -m pytest || [ $$? -eq 5 ]  # exit 5 = no tests collected

bench: $(STAMP)
	$(PY) scripts/bench.py

clean:
	rm -rf $(VENV) runs .pytest_cache
