"""Ray's start-up (diagrams.cluster): refused addresses fail at once with a clear error, and
the single-process paths never load Ray."""

import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from diagrams.cluster import ClusterError, connect

ROOT = Path(__file__).parents[1]


def closed_port() -> int:
    with socket.socket() as probe:  # a port just freed: nothing listens there
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_an_address_nothing_answers_at_is_refused_within_seconds():
    start = time.monotonic()
    with pytest.raises(ClusterError, match="no Ray cluster answers at '127.0.0.1:"):
        connect(f"127.0.0.1:{closed_port()}")
    assert time.monotonic() - start < 10  # Ray's own ray.init waits minutes


def test_generate_data_with_an_unreachable_cluster_exits_2_and_writes_nothing(tmp_path):
    out = tmp_path / "data"
    command = [sys.executable, "scripts/generate_data.py", "--frames", "10", "--workers", "2"]
    command += ["--ray-address", f"127.0.0.1:{closed_port()}", "--out", str(out)]
    result = subprocess.run(command, capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines()[-1].startswith("error: no Ray cluster answers")
    assert not out.exists()


def test_the_single_process_paths_do_not_load_ray():
    modules = "diagrams.data.generation, learned_systems.ivg.training"
    modules += ", learned_systems.visuomotor.loop"  # make demo's servo loop
    code = f"import sys, {modules}; print('ray' in sys.modules)"
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "False"
