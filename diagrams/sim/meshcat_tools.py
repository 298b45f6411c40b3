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


def recorded_meshcat(enabled: bool) -> Meshcat | None:
    """For a script's --meshcat: a localhost Meshcat (its URL printed) that records the
    run for save_recording; None when not `enabled`."""
    if not enabled:
        return None
    meshcat = start_meshcat()
    print(f"Meshcat: {meshcat.web_url()}")
    meshcat.StartRecording()
    return meshcat


def write_run_config(folder: str | Path, args, **extra) -> Path:
    """Creates the run folder and writes its config.json: a script's parsed arguments
    (an argparse.Namespace; paths as strings) and `extra` entries."""
    import json

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    resolved = {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()}
    resolved.update(extra)
    path = folder / "config.json"
    path.write_text(json.dumps(resolved, indent=2, default=str))
    return path
