"""Meshcat (localhost only, recordings), the default motion and the simulate script."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from diagrams.sim.drivers import gravity_compensation
from diagrams.sim.meshcat_tools import save_recording, start_meshcat
from diagrams.sim.motions import SinusoidalJointVelocity
from diagrams.sim.scenarios import load_scenario
from diagrams.sim.station import add_plant, make_station

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def meshcat():
    return start_meshcat()


def test_meshcat_binds_to_localhost(meshcat):
    assert meshcat.web_url().startswith("http://localhost:")


def test_station_in_meshcat_records_a_standalone_html(meshcat, tmp_path):
    empty_scene = len(meshcat.StaticHtml())
    station = make_station(load_scenario("baxter"), meshcat)
    context = station.CreateDefaultContext()
    station.GetInputPort("baxter.velocity_command").FixValue(context, np.full(7, 0.2))
    meshcat.StartRecording()
    Simulator(station, context).AdvanceTo(0.2)
    assert meshcat.HasPath("/drake/visualizer/baxter/right_upper_shoulder")
    assert meshcat.HasPath("/drake/camera0/point_cloud")
    html = save_recording(meshcat, tmp_path / "run.html").read_text()
    assert html.startswith("<!DOCTYPE html>") and html.rstrip().endswith("</html>")
    assert len(html) > empty_scene + 100_000  # the robot's geometry and its animation


def test_sinusoid_integrates_to_the_position_sinusoid():
    motion = SinusoidalJointVelocity(np.array([0.3, 0.2]), frequency=0.5)
    context = motion.CreateDefaultContext()
    times = np.linspace(0, 2, 2001)
    velocities = []
    for t in times:
        context.SetTime(t)
        velocities.append(motion.get_output_port().Eval(context))
    velocities = np.array(velocities)
    positions = np.concatenate(
        [[0], np.cumsum((velocities[1:] + velocities[:-1]) / 2 * np.diff(times)[0], axis=0)[:, 0]]
    )
    phase = 0.0
    expected = 0.3 * (np.sin(np.pi * times + phase) - np.sin(phase))
    np.testing.assert_allclose(positions, expected, atol=1e-6)


def test_gravity_compensation_cancels_gravity_on_actuated_joints():
    builder = DiagramBuilder()
    plant, _ = add_plant(builder, load_scenario("baxter"))
    compensation = gravity_compensation(plant)
    plant_context = plant.CreateDefaultContext()
    comp_context = compensation.CreateDefaultContext()
    compensation.get_input_port().FixValue(
        comp_context, plant.GetPositionsAndVelocities(plant_context)
    )
    u = compensation.get_output_port().Eval(comp_context)
    tau_g = plant.CalcGravityGeneralizedForces(plant_context)
    np.testing.assert_allclose(
        plant.MakeActuationMatrix() @ u,
        -tau_g * (np.abs(plant.MakeActuationMatrix()).sum(axis=1) > 0),
    )
    s1 = plant.GetJointByName("right_s1")
    assert abs(u[plant.GetJointActuatorByName("right_s1_motor").index()]) > 20  # N·m, the shoulder
    assert s1.num_velocities() == 1


def run_script(*args, timeout=120):
    return subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "simulate.py"), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_simulate_help_documents_every_option():
    result = run_script("--help")
    assert result.returncode == 0
    for option in ["--scenario", "--duration", "--meshcat", "--record", "--visual-variant"]:
        assert option in result.stdout


def test_simulate_runs_and_reports(tmp_path):
    record = tmp_path / "rec.html"
    result = run_script("--scenario", "baxter", "--duration", "0.3", "--record", str(record))
    assert result.returncode == 0, result.stderr
    assert "real-time factor" in result.stdout and "right_s0=" in result.stdout
    assert record.exists() and record.stat().st_size > 10_000


def test_simulate_rejects_an_unknown_scenario():
    result = run_script("--scenario", "nonexistent")
    assert result.returncode == 2
    assert "unknown scenario 'nonexistent'" in result.stderr


@pytest.mark.slow
def test_simulate_log_writes_a_readable_mcap_and_recover_repairs_a_cut(tmp_path):
    from diagrams.logs.mcap_reader import LogReader

    result = run_script("--scenario", "baxter", "--duration", "0.5", "--out", str(tmp_path / "run"))
    assert result.returncode == 0, result.stderr
    assert "MB per simulated second" in result.stdout
    log = tmp_path / "run" / "log.mcap"
    topics = LogReader(log).topics()
    assert topics["/camera0/depth"] == ("foxglove.RawImage", 16)
    # cut the file in the middle of its data, as a crash would, and repair it
    data = log.read_bytes()
    cut = tmp_path / "cut.mcap.partial"
    cut.write_bytes(data[: len(data) * 2 // 3])
    repaired = tmp_path / "repaired.mcap"
    result = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "mcap_recover.py"), str(cut), str(repaired)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
    assert "recovered" in result.stdout
    recovered = LogReader(repaired).topics()
    assert 0 < recovered["/baxter/joint_states"][1] <= 16
