"""Argument types and checks shared by the command-line scripts (no torch here), and
flags derived from a config dataclass's fields (`add_config_arguments`).

Each type raises `argparse.ArgumentTypeError`, so argparse prints a one-line error that
names the argument and exits with code 2 before anything is built or written."""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import math
import os
import re
import textwrap
import typing
from pathlib import Path

_NEGATIVE_NUMBER = re.compile(r"^-\.?\d")


def _number(text: str, kind, what: str):
    try:
        value = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def _bounded(kind, what: str, holds, requirement: str, doc: str):
    def parse(text: str):
        value = _number(text, kind, what)
        if not holds(value):
            raise argparse.ArgumentTypeError(f"must be {requirement}, not {value}")
        return value

    parse.__doc__ = doc
    return parse


positive_int = _bounded(
    int, "an integer", lambda v: v >= 1, "1 or more", "An integer ≥ 1 (counts: steps, tasks)."
)
nonnegative_int = _bounded(int, "an integer", lambda v: v >= 0, "0 or more", "An integer ≥ 0.")
positive_float = _bounded(
    float, "a number", lambda v: v > 0, "positive", "A finite number > 0 (rates, durations)."
)
nonnegative_float = _bounded(float, "a number", lambda v: v >= 0, "0 or more", "A number ≥ 0.")
finite_float = _bounded(float, "a number", lambda v: True, "finite", "A finite number.")
fraction = _bounded(
    float, "a number", lambda v: 0 <= v <= 1, "between 0 and 1", "A share in [0, 1]."
)
gain = _bounded(
    float, "a number", lambda v: 0 < v <= 1, "in (0, 1]", "A filter gain in (0, 1] (1: none)."
)


def script_parser(doc: str, whole: bool = False) -> argparse.ArgumentParser:
    """A script's parser, described by the first paragraph of its docstring `doc` (or,
    `whole`, by all of it, as written). Flags must be written whole: an abbreviation, or
    a renamed flag that happens to begin another (`--log` of `--log-image-period`), is
    refused rather than read as that one."""
    if whole:
        return argparse.ArgumentParser(
            description=doc,
            formatter_class=argparse.RawDescriptionHelpFormatter,
            allow_abbrev=False,
        )
    return argparse.ArgumentParser(description=doc.split("\n\n")[0], allow_abbrev=False)


def finite_vector(size: int, unit: str = "rad"):
    """A type for `size` comma-separated finite numbers (e.g. 7 joint angles)."""

    def parse(text: str) -> list[float]:
        parts = [p for p in text.replace(" ", "").split(",") if p]
        if len(parts) != size:
            raise argparse.ArgumentTypeError(
                f"expected {size} comma-separated values ({unit}), got {len(parts)}"
            )
        return [_number(p, float, "a number") for p in parts]

    return parse


def with_negative_values(argv: list[str], options: tuple[str, ...]) -> list[str]:
    """argv with `--option -0.3,...` written `--option=-0.3,...` for the given options,
    which argparse would otherwise read as an option of its own."""
    fixed, i = [], 0
    while i < len(argv):
        token = argv[i]
        if token in options and i + 1 < len(argv) and _NEGATIVE_NUMBER.match(argv[i + 1]):
            fixed.append(f"{token}={argv[i + 1]}")
            i += 2
            continue
        fixed.append(token)
        i += 1
    return fixed


def output_folder(text: str) -> Path:
    """A run folder to write into: it may exist as a folder, never as a file, and the
    nearest existing folder above it must be writable."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{path} is a file, not a folder")
    existing = path if path.exists() else next(p for p in path.absolute().parents if p.exists())
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"cannot write into {existing}")
    return path


def writable_file(text: str) -> Path:
    """A file to write: not a folder, in a folder that exists or can be made there
    (`output_folder`)."""
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{path} is a folder, not a file")
    output_folder(str(path.parent))
    return path


def existing_file(text: str) -> Path:
    path = Path(text)
    if not path.is_file():
        raise argparse.ArgumentTypeError(f"no such file: {path}")
    return path


def ray_address(text: str) -> str:
    """A Ray cluster's address (diagrams.cluster): auto, or HOST:PORT of its head."""
    host, _, port = text.rpartition(":")
    if text != "auto" and not (host and port.isdigit()):
        raise argparse.ArgumentTypeError(f"expected auto or HOST:PORT, not {text!r}")
    return text


def field_docs(cls) -> dict[str, str]:
    """The docstring of each field of the dataclass `cls` (the string literal under the
    field in the class body, as attribute docstrings are written), whitespace collapsed."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    body = tree.body[0].body
    docs = {}
    for field, after in zip(body, body[1:], strict=False):
        if (
            isinstance(field, ast.AnnAssign)
            and isinstance(field.target, ast.Name)
            and isinstance(after, ast.Expr)
            and isinstance(after.value, ast.Constant)
            and isinstance(after.value.value, str)
        ):
            docs[field.target.id] = " ".join(after.value.value.split())
    return docs


def add_config_arguments(
    parser: argparse.ArgumentParser | argparse._ArgumentGroup,
    cls,
    types: dict,
    defaults=None,
    prefix: str = "",
) -> list[str]:
    """A flag for each field of the dataclass `cls` that `types` names, derived from the
    field: `--{prefix}field-name` (`prefix` in the flag's spelling, e.g. "exact-"), its
    help the field's docstring. `types[name]` parses one value (`positive_int`, ...), or
    is a list of the values allowed; a tuple field takes as many values as its default
    holds; a bool field is a switch to the other value, `--field-name` or, for a field
    that is True by default, `--no-field-name`. Each flag defaults to None, so that a
    preset's value stands unless the flag is given (`config_changes`), or, with
    `defaults` (an instance of `cls`: its values, shown in the help), to that instance's
    value. Returns the fields' names, in order."""
    hints, docs = typing.get_type_hints(cls), field_docs(cls)
    if defaults is None:
        values = {f.name: f.default for f in dataclasses.fields(cls)}
    else:
        values = {f.name: getattr(defaults, f.name) for f in dataclasses.fields(cls)}
    dest_prefix = prefix.replace("-", "_")
    for name, kind in types.items():
        if name not in hints:
            raise KeyError(f"{cls.__name__} has no field {name!r}")
        flag, default = "--" + prefix + name.replace("_", "-"), values[name]
        help_text = docs.get(name, "").replace("%", "%%") or None
        if defaults is not None and hints[name] is not bool and default is not None:
            shown = " ".join(map(str, default)) if isinstance(default, tuple) else default
            help_text = f"{help_text or ''} Default: {shown}.".strip()
        keywords = {
            "dest": dest_prefix + name,
            "help": help_text,
            "default": default if defaults is not None else None,
        }
        if hints[name] is bool:
            if default:
                flag = "--" + prefix + "no-" + name.replace("_", "-")
                keywords["help"] = f"{name} off. {help_text or ''}".strip()
            parser.add_argument(flag, action="store_const", const=not default, **keywords)
        elif isinstance(kind, list | tuple):
            parser.add_argument(flag, choices=list(kind), **keywords)
        elif isinstance(default, tuple):
            parser.add_argument(flag, type=kind, nargs=len(default), metavar="N", **keywords)
        else:
            parser.add_argument(flag, type=kind, **keywords)
    return list(types)


def config_changes(args: argparse.Namespace, names: list[str], prefix: str = "") -> dict:
    """The fields among `names` that the command line gave (`add_config_arguments`, with
    the same `prefix`), lists of values as tuples."""
    changes = {}
    for name in names:
        value = getattr(args, prefix.replace("-", "_") + name)
        if value is not None:
            changes[name] = tuple(value) if isinstance(value, list) else value
    return changes
