"""A training run's folder, one contract for every training loop (flow models,
Dynamics-Nets, IVG and its baselines):

    config.json           the resolved configuration (a resumed run's own beside it)
    metrics.csv ...       CSV logs, one row per logged step, flushed as written
    checkpoints/last.pt   the latest state, from which `resume` continues exactly
    checkpoints/best.pt   where a loop keeps its best model
    results.json          what the run measured (`write_results`; every script's run or
                          evaluation folder names it so)

A folder that holds a run is refused unless resumed, and resuming a folder that holds
none is refused too; a resumed run's logs drop the rows written after the checkpoint it
continues from (a crash's), so that every row is one the resumed run would write.
"""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path

RESULTS_FILE = "results.json"
"""What a script's run folder measured, one name for every script."""
LEGACY_RESULTS_FILES = ("result.json", "summary.json")
"""The names earlier versions wrote it under, still read."""


class RunFolderError(ValueError):
    """A folder that holds a run where none was asked to be resumed, or the reverse."""


class RunFolder:
    """The run folder at `path`. `resume`: continue the run it holds (RunFolderError if
    it holds none); without it a folder holding one is refused. The folder is made when
    the configuration is written, so a refused run leaves nothing behind."""

    def __init__(self, path: str | Path, resume: bool = False):
        self.path = Path(path)
        self.last = self.path / "checkpoints" / "last.pt"
        self.best = self.last.with_name("best.pt")
        if self.path.exists() and not self.path.is_dir():
            raise RunFolderError(f"{self.path} is a file, not a run folder")
        if resume and not self.last.is_file():
            raise RunFolderError(f"{self.path} holds no checkpoints/last.pt to resume")
        if not resume and self.last.exists():
            raise RunFolderError(f"{self.path} already holds a run; resume it (--resume)")
        self.resuming = resume

    def write_config(self, record: dict, name: str = "config.json") -> Path:
        """Writes `record` as JSON (values JSON does not know as strings) to `name`."""
        self.path.mkdir(parents=True, exist_ok=True)
        target = self.path / name
        target.write_text(json.dumps(record, indent=1, default=str))
        return target

    def log(self, name: str, fields: list[str], column: str, upto: float) -> CsvLog:
        """The CSV log `name` under `fields`: a fresh file for a new run; for a resumed
        one the existing file with only its rows whose `column` is ≤ `upto` (the resumed
        checkpoint's count) kept."""
        self.path.mkdir(parents=True, exist_ok=True)
        if not self.resuming:
            return CsvLog(self.path / name, fields, restart=True)
        return CsvLog(self.path / name, fields, keep=lambda row: float(row[column]) <= upto)


def run_folder_problem(path: str | Path, resume: bool) -> str | None:
    """What a script's `--out PATH [--resume]` asks that the folder cannot give, as a
    one-line error naming the flag, or None: the check `RunFolder` makes, before a
    script builds anything."""
    try:
        RunFolder(path, resume)
    except RunFolderError as error:
        return f"{'--resume' if resume else '--out'}: {error}"
    return None


def read_csv(path: Path) -> list[dict]:
    """The rows of a CSV file with a header (a `CsvLog`'s), as dicts of strings."""
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


class CsvLog:
    """Rows appended to a CSV file as they come (flushed each row, so a run cut short
    keeps its metrics); keys outside `fields` dropped, missing ones left empty. A new file,
    or any with `restart`, starts with the header; an existing file whose header is not
    `fields` (a run resumed by a newer version) is first rewritten under `fields` followed
    by the columns only it has, its rows' values kept, so every row matches the header (a
    row longer than the old header, appended by a version that logged more columns without
    rewriting it, has its extra values put under the new columns, in order). `keep`: the
    file is rewritten with only the rows it accepts (a resumed run drops those written
    after the checkpoint it resumes from)."""

    def __init__(self, path: Path, fields: list[str], restart: bool = False, keep=None):
        fields, rows, append = list(fields), [], False
        if path.exists() and not restart:
            with open(path, newline="") as f:
                reader = csv.DictReader(f)
                old = reader.fieldnames or []
                append = old == fields and keep is None
                rows = [] if append else list(reader)  # read only to be rewritten
            rows = [row for row in rows if keep is None or keep(row)]
            added = [name for name in fields if name not in old]
            for row in rows:
                row.update(zip(added, row.pop(None, None) or [], strict=False))
            fields += [name for name in old if name not in fields]
        self.file = open(path, "a" if append else "w", newline="")  # noqa: SIM115
        self.writer = csv.DictWriter(self.file, fields, extrasaction="ignore")
        if not append:  # a new file, or one rewritten under the new header
            self.writer.writeheader()
            self.writer.writerows(rows)
            self.file.flush()

    def write(self, row: dict) -> None:
        self.writer.writerow(row)
        self.file.flush()

    def close(self) -> None:
        self.file.close()


def _json_safe(value):
    """`value` with every non-finite float as None (JSON has no NaN; Foxglove and strict
    readers refuse it)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    return value


def results_text(results: dict) -> str:
    """`results` as results.json's JSON text, non-finite numbers as null."""
    return json.dumps(_json_safe(results), indent=1, default=str, allow_nan=False)


def write_results(folder: str | Path, results: dict) -> Path:
    """Writes `results` as the folder's results.json, whole or not at all (a temporary
    file renamed over it), non-finite numbers as null; returns its path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    target, partial = folder / RESULTS_FILE, folder / f".{RESULTS_FILE}.partial"
    partial.write_text(results_text(results))
    os.replace(partial, target)
    return target


def read_results(folder: str | Path) -> dict | None:
    """A run folder's results.json (or the file an earlier version wrote it as), or None
    when it has none."""
    for name in (RESULTS_FILE, *LEGACY_RESULTS_FILES):
        path = Path(folder) / name
        if path.is_file():
            return json.loads(path.read_text())
    return None


def finish_run(
    out: str | Path | None,
    results: dict | None = None,
    meshcat=None,
    json_path: str | Path | None = None,
) -> None:
    """A script's common end. With a run folder `out`: its results.json (`results`, if
    given) and meshcat.html (what `meshcat`, a `recorded_meshcat`, recorded, if given),
    then "run folder: OUT" printed; with `json_path` (a script's --json), `results`
    written there too, as results.json holds them."""
    if out is not None:
        if results is not None:
            write_results(out, results)
        if meshcat is not None:
            from diagrams.sim.meshcat_tools import save_recording

            save_recording(meshcat, Path(out) / "meshcat.html")
        print(f"run folder: {out}")
    if json_path is not None and results is not None:
        path = Path(json_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(results_text(results))
