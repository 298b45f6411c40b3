"""The one-way import rule: diagrams never imports torch or learned_systems, and the
pure-torch modules of learned_systems load no Drake."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
PURE_TORCH = [
    "common.se3",
    "common.checkpoints",
    "flow.networks",
    "flow.losses",
    "visuomotor.servo",
    "dynamics.mppi",
    "ivg.model",
    "ivg.mpo",
]


def imported_roots(path: Path) -> set[str]:
    """The top-level package of every module that `path` imports, at any depth."""
    roots = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            roots |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            roots.add(node.module.split(".")[0])
    return roots


@pytest.mark.parametrize(
    "path", sorted((ROOT / "diagrams").rglob("*.py")), ids=lambda p: str(p.relative_to(ROOT))
)
def test_diagrams_imports_neither_torch_nor_learned_systems(path):
    assert not imported_roots(path) & {"torch", "learned_systems"}


def test_the_pure_torch_modules_load_no_drake():
    modules = ", ".join(f"learned_systems.{m}" for m in PURE_TORCH)
    code = (
        f"import sys; import {modules}; "
        "print(sorted(m for m in ('pydrake', 'diagrams') if m in sys.modules))"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"
