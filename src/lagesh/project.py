"""The LaGeSh project file: a versioned JSON document.

Layout (version 1)::

    {
      "format": "lagesh-project",
      "version": 1,
      "parameters": {"k_psi": 100000.0, "c_psi": 50.0, ...},
      "settings": {"model": "1dof", "stable_region": {...}, ...}
    }

``parameters`` holds any subset of the parameter names (missing ones take
their defaults; unknown names are an error). ``settings`` holds each GUI
tab's settings; the CLI's ``--params`` reads only ``parameters``. Saving is
atomic: the document is written to a temporary file in the same folder and
renamed over the target, so a crash never leaves half a file.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from lagesh.errors import LageshInputError, ProjectFileError
from lagesh.models import GearParameters

FORMAT = "lagesh-project"
VERSION = 1
SUFFIX = ".lagesh.json"
#: Largest project file read (bytes) and deepest nesting of its JSON: a project is a
#: few kilobytes, nested four or five levels.
MAX_PROJECT_BYTES = 10_000_000
MAX_PROJECT_DEPTH = 32


@dataclass(frozen=True)
class Project:
    """Parameters plus the GUI's per-tab settings."""

    parameters: GearParameters = field(default_factory=GearParameters)
    settings: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "version": VERSION,
            "parameters": self.parameters.scalar_dict(),
            "settings": self.settings,
        }


def project_from_json(doc: object, source: str = "project") -> Project:
    """Validate a decoded JSON document and build a :class:`Project`."""
    if not isinstance(doc, dict):
        raise ProjectFileError(f"{source}: not a LaGeSh project (the top level must be an object)")
    if doc.get("format") != FORMAT:
        raise ProjectFileError(f"{source}: not a LaGeSh project (\"format\" must be {FORMAT!r})")
    version = doc.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or not 1 <= version <= VERSION:
        raise ProjectFileError(
            f"{source}: unsupported project version {version!r}; this LaGeSh reads 1 to {VERSION}"
        )
    values = doc.get("parameters", {})
    if not isinstance(values, dict):
        raise ProjectFileError(f"{source}: \"parameters\" must be an object of name: number")
    for name, v in values.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ProjectFileError(f"{source}: parameter {name} = {v!r} is not a number")
    settings = doc.get("settings", {})
    if not isinstance(settings, dict):
        raise ProjectFileError(f"{source}: \"settings\" must be an object")
    try:
        params = GearParameters.from_mapping(values)
    except LageshInputError as exc:
        raise ProjectFileError(f"{source}: {exc}") from None
    return Project(params, settings)


def read_limited_text(p: Path, what: str, limit: int) -> str:
    """The UTF-8 text of a small regular file; refuses devices, folders and files over ``limit``."""
    try:
        if not p.is_file():
            if not p.exists():
                raise ProjectFileError(f"{p}: no such file")
            kind = "a folder" if p.is_dir() else "not a regular file"
            raise ProjectFileError(f"{p}: {kind}; a {what} is a small text file")
        with p.open("rb") as fh:
            data = fh.read(limit + 1)
    except FileNotFoundError:
        raise ProjectFileError(f"{p}: no such file") from None
    except OSError as exc:
        raise ProjectFileError(f"{p}: cannot be read ({exc.strerror or exc})") from None
    if len(data) > limit:
        raise ProjectFileError(f"{p}: larger than {limit // 1_000_000} MB; a {what} is a small "
                               f"text file (allowed: at most {limit:,} bytes)")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ProjectFileError(f"{p}: not UTF-8 text (byte {exc.start})") from None


def _depth(doc: object, limit: int) -> int:
    """Nesting depth of a decoded JSON document, counted up to ``limit + 1``."""
    stack = [(doc, 1)]
    deepest = 0
    while stack:
        node, d = stack.pop()
        deepest = max(deepest, d)
        if deepest > limit:
            break
        if isinstance(node, dict):
            stack.extend((v, d + 1) for v in node.values())
        elif isinstance(node, list):
            stack.extend((v, d + 1) for v in node)
    return deepest


def load_project(path: str | os.PathLike[str]) -> Project:
    """Read and validate a project file; any problem raises :class:`ProjectFileError`."""
    p = Path(path)
    text = read_limited_text(p, "LaGeSh project", MAX_PROJECT_BYTES)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ProjectFileError(f"{p}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
    except RecursionError:
        doc = None
    if doc is None or _depth(doc, MAX_PROJECT_DEPTH) > MAX_PROJECT_DEPTH:
        raise ProjectFileError(f"{p}: nested deeper than {MAX_PROJECT_DEPTH} levels; "
                               "not a LaGeSh project")
    return project_from_json(doc, str(p))


@contextmanager
def atomic_text_file(path: str | os.PathLike[str]) -> Iterator[TextIO]:
    """A text file that appears at ``path`` only complete: written to a temporary file
    beside it, synced and renamed over it on success, deleted on any failure or cancel."""
    target = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent or ".")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_atomic(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_text_file`)."""
    with atomic_text_file(path) as fh:
        fh.write(text)


def save_project(path: str | os.PathLike[str], project: Project) -> None:
    """Save ``project`` as JSON, atomically."""
    try:
        write_atomic(path, json.dumps(project.to_json(), indent=2, sort_keys=False) + "\n")
    except OSError as exc:
        raise ProjectFileError(f"{path}: cannot be saved ({exc.strerror or exc})") from None
