"""Shared fixtures: stations are costly to build (~1 s), so tests share them per module."""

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
