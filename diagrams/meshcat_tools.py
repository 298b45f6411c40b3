"""Meshcat helpers: a localhost-only server and standalone HTML recordings."""

from __future__ import annotations

from pathlib import Path

from pydrake.geometry import Meshcat, MeshcatParams


def start_meshcat(port: int | None = None) -> Meshcat:
    """A Meshcat server bound to localhost only (Drake's default is every interface);
    port None or 0 picks a free port."""
    params = MeshcatParams()
    params.host = "localhost"
    if port:
        params.port = port
    return Meshcat(params)


def save_recording(meshcat: Meshcat, path: str | Path) -> Path:
    """Publishes the animation recorded so far and writes Meshcat's scene as one
    standalone HTML file (transforms and properties replay; changing point clouds do not)."""
    meshcat.StopRecording()
    meshcat.PublishRecording()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(meshcat.StaticHtml())
    return path
