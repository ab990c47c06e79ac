"""The LaGeSh project file: a versioned JSON document.

Layout (version 2)::

    {
      "format": "lagesh-project",
      "version": 2,
      "model": {"name": "dst7"},
      "parameters": {"e": 0.16, "V": 30.0, ...},
      "settings": {"stable_region": {...}, ...}
    }

``model`` names a bundled model, or — for a model file — also records the
file's ``path`` and the ``sha256`` of its text; the file is reopened from
there, and a file that has changed since is opened with a note saying so.
``parameters`` holds any subset of that model's parameters (missing ones
take their defaults; unknown names are an error). ``settings`` holds each
GUI tab's settings; the CLI's ``--params`` reads the model and the
parameters. Version 1 files (the thesis models' parameters, the model in
``settings.parameters.model``) are read too. Saving is atomic: the document
is written to a temporary file in the same folder and renamed over the
target, so a crash never leaves half a file; the file gets the permissions
a plain write would give it (an existing file's own, else 0666 less the
umask).
"""

from __future__ import annotations

import json
import os
import stat
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from lagesh.errors import LageshInputError, ProjectFileError
from lagesh.models import BUNDLED, GearModel, GearParameters, get_model

FORMAT = "lagesh-project"
VERSION = 2
SUFFIX = ".lagesh.json"
#: Largest project file read (bytes) and deepest nesting of its JSON: a project is a
#: few kilobytes, nested four or five levels.
MAX_PROJECT_BYTES = 10_000_000
MAX_PROJECT_DEPTH = 32


@dataclass(frozen=True)
class Project:
    """The model, its parameters, and the GUI's per-tab settings."""

    parameters: GearParameters = field(default_factory=GearParameters)
    settings: dict[str, Any] = field(default_factory=dict)
    model: str = "1dof"  #: the model's name (a bundled one, or an opened file's)
    notes: tuple[str, ...] = ()  #: what the reader should know (e.g. a changed model file)
    version: int = VERSION  #: the version of the file it was read from

    def to_json(self) -> dict[str, Any]:
        m = get_model(self.model)
        entry = model_entry(m)
        return {
            "format": FORMAT,
            "version": VERSION,
            "model": entry,
            "parameters": m.bind(self.parameters).scalar_dict(),
            "settings": self.settings,
        }


def _model_of(doc: dict[str, Any], version: int, source: str) -> tuple[GearModel, list[str]]:
    """The project's model (opened if it is a file) and any notes about it."""
    if version == 1:
        settings = doc.get("settings", {})
        tab = settings.get("parameters", {}) if isinstance(settings, dict) else {}
        name = tab.get("model", "1dof") if isinstance(tab, dict) else "1dof"
        if name not in ("1dof", "2dof"):
            raise ProjectFileError(f"{source}: settings.parameters.model = {name!r}; a version 1 "
                                   "project has allowed: 1dof, 2dof")
        return get_model(name), []
    entry = doc.get("model", {"name": "1dof"})
    if not isinstance(entry, dict) or not isinstance(entry.get("name"), str):
        raise ProjectFileError(f"{source}: \"model\" must be an object with a \"name\"")
    return model_from_entry(entry, source)


def model_entry(m: GearModel) -> dict[str, Any]:
    """How a project records a model: a bundled one by its name; a model file also by its
    path and the sha256 of its text; a model with its airframe's modes replaced also by the
    model it was made from (``base``) and the modal table (``airframe``: path, sha256)."""
    entry: dict[str, Any] = {"name": m.name}
    base = m.source.base or m.name
    if base not in BUNDLED:
        entry.update(path=str(Path(m.source.origin).resolve()), sha256=m.source.sha256)
    if m.source.replaced:
        _, table, sha = m.source.replaced[0]
        entry.update(base=base, airframe={"path": table, "sha256": sha})
    return entry


def model_from_entry(entry: dict[str, Any], source: str) -> tuple[GearModel, list[str]]:
    """The model a project's entry (:func:`model_entry`) records, reopened, and notes on
    what changed since; :class:`ProjectFileError` if it cannot be had."""
    airframe = entry.get("airframe")
    if airframe is None:
        return _model_file(entry, source)
    base_name = entry.get("base")
    if not isinstance(airframe, dict) or not isinstance(airframe.get("path"), str) \
            or not isinstance(base_name, str):
        raise ProjectFileError(f"{source}: model {entry['name']!r}: \"airframe\" must be an "
                               "object with a \"path\", and \"base\" the model's name")
    base, notes = _model_file(dict(entry, name=base_name), source)
    from lagesh.models.airframe_swap import with_airframe
    try:
        model = with_airframe(base, airframe["path"])
    except LageshInputError as exc:
        raise ProjectFileError(f"{source}: the airframe modes of {entry['name']!r} cannot be "
                               f"applied — {exc}") from None
    if model.name != entry["name"]:
        raise ProjectFileError(f"{source}: the airframe modes now make the model "
                               f"{model.name!r}, not {entry['name']!r}")
    if airframe.get("sha256") not in (None, model.source.replaced[0][2]):
        notes.append(f"the modal table {airframe['path']} has changed since this project "
                     "was saved")
    return model, notes


def _model_file(entry: dict[str, Any], source: str) -> tuple[GearModel, list[str]]:
    name, path = entry["name"], entry.get("path")
    if name in BUNDLED:
        return get_model(name), []
    if not isinstance(path, str):
        raise ProjectFileError(f"{source}: model {name!r} is no bundled model and the project "
                               "names no file for it (\"path\")")
    try:
        model = get_model(Path(path))
    except LageshInputError as exc:
        raise ProjectFileError(f"{source}: its model file cannot be opened — {exc}") from None
    notes = []
    if model.name != name:
        raise ProjectFileError(f"{source}: {path} now holds the model {model.name!r}, not "
                               f"{name!r} as when the project was saved")
    if entry.get("sha256") not in (None, model.source.sha256):
        notes.append(f"the model file {path} has changed since this project was saved")
    return model, notes


def json_kind(doc: object) -> str:
    """What a decoded JSON value is, in words: "null", "true", "a number", "an array", …"""
    if doc is None or isinstance(doc, bool):
        return json.dumps(doc)
    if isinstance(doc, (int, float)):
        return "a number"
    if isinstance(doc, str):
        return "a string"
    return "an array" if isinstance(doc, list) else "an object"


def project_from_json(doc: object, source: str = "project") -> Project:
    """Validate a decoded JSON document and build a :class:`Project`."""
    if not isinstance(doc, dict):
        raise ProjectFileError(f"{source}: not a LaGeSh project (the top level must be an "
                               f"object): the file holds {json_kind(doc)}")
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
    model, notes = _model_of(doc, version, source)
    try:
        if version == 1:  # the thesis's parameters, all of them (both thesis models use them)
            params = GearParameters.from_mapping(values)
        else:
            params = model.defaults(**values)
    except LageshInputError as exc:
        raise ProjectFileError(f"{source}: {exc}") from None
    return Project(params, settings, model.name, tuple(notes), version)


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
    return project_from_json(parse_small_json(text, p, "LaGeSh project"), str(p))


def parse_small_json(text: str, p: Path, what: str) -> Any:
    """The JSON document of the small file ``p`` (a ``what``), refused with one line
    (:class:`ProjectFileError`) if it is not JSON, holds an integer longer than
    :data:`MAX_INTEGER_DIGITS` digits or is nested deeper than :data:`MAX_PROJECT_DEPTH`."""
    too_deep = False
    try:
        doc = json.loads(text, parse_int=_project_int)
    except json.JSONDecodeError as exc:
        raise ProjectFileError(f"{p}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
    except _IntegerTooLong as exc:
        raise ProjectFileError(f"{p}: holds an integer of {exc.digits:,} digits; not a valid "
                               f"{what} (allowed: at most {MAX_INTEGER_DIGITS} digits)"
                               ) from None
    except RecursionError:
        too_deep = True
    if too_deep or _depth(doc, MAX_PROJECT_DEPTH) > MAX_PROJECT_DEPTH:
        raise ProjectFileError(f"{p}: nested deeper than {MAX_PROJECT_DEPTH} levels; "
                               f"not a {what}")
    return doc


#: Longest integer literal a project file may hold: anything a project stores as an integer
#: (a version, a grid size, a seed) has a few digits; a double holds at most 309.
MAX_INTEGER_DIGITS = 30


class _IntegerTooLong(ValueError):
    def __init__(self, digits: int) -> None:
        super().__init__(digits)
        self.digits = digits


def _project_int(text: str) -> int:
    """``json.loads``'s ``parse_int``: refuses integers too long to be a project's before
    Python converts them (beyond 4300 digits it raises ValueError; far fewer overflow a float)."""
    digits = len(text.lstrip("-"))
    if digits > MAX_INTEGER_DIGITS:
        raise _IntegerTooLong(digits)
    return int(text)


@contextmanager
def atomic_text_file(path: str | os.PathLike[str]) -> Iterator[TextIO]:
    """A text file that appears at ``path`` only complete: written to a temporary file
    beside it, synced and renamed over it on success, deleted on any failure or cancel."""
    target = Path(path)
    mode = _new_file_mode(target)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent or ".")
    try:
        os.chmod(tmp, mode)  # mkstemp makes it 0600; the file gets what open() would give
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


def _new_file_mode(target: Path) -> int:
    """The permissions ``open(target, "w")`` would leave: an existing file's own, else
    0o666 without the umask."""
    try:
        return stat.S_IMODE(target.stat().st_mode)
    except OSError:
        return 0o666 & ~current_umask()


def current_umask() -> int:
    """The process's umask, read without changing it where the system says it (Linux);
    elsewhere set and restored at once."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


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
