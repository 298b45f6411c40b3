"""Shared fixtures: stations are costly to build (~1 s), so tests share them per module."""

import os
import signal
import threading
import time

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from diagrams.sim.scenarios import load_scenario
from diagrams.sim.station import make_station


@pytest.fixture(scope="module")
def baxter_station():
    return make_station(load_scenario("baxter"))


@pytest.fixture
def baxter_sim(baxter_station):
    """A fresh simulator over the shared Baxter station, with a zero velocity command."""
    context = baxter_station.CreateDefaultContext()
    command = baxter_station.GetInputPort("baxter.velocity_command")
    command.FixValue(context, np.zeros(7))
    simulator = Simulator(baxter_station, context)
    simulator.Initialize()
    return simulator, context, command


class RayTaskKiller(threading.Thread):
    """Kills (SIGKILL) the first process of this machine seen running `task`
    ("Class.method": Ray titles an actor's process `ray::Class.method` while it runs the
    method), polling every 10 ms for at most `timeout` s; `killed` is its pid."""

    def __init__(self, task: str, timeout: float = 300.0):
        super().__init__(daemon=True)
        self.title, self.timeout, self.killed = f"ray::{task}".encode(), timeout, None
        self.start()

    def run(self) -> None:
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            for entry in os.scandir("/proc"):
                if not entry.name.isdigit():
                    continue
                try:
                    with open(f"/proc/{entry.name}/cmdline", "rb") as file:
                        title = file.read().split(b"\0")[0].strip()
                except OSError:  # the process ended
                    continue
                if title == self.title:
                    os.kill(int(entry.name), signal.SIGKILL)
                    self.killed = int(entry.name)
                    return
            time.sleep(0.01)


@pytest.fixture
def kill_ray_task():
    """`kill_ray_task("Class.method")` starts a RayTaskKiller and returns it."""
    killers = []
    yield lambda task: killers.append(RayTaskKiller(task)) or killers[-1]
    for killer in killers:
        killer.join(timeout=1)
