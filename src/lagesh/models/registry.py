"""Which models there are: the bundled model files, and files a user opens.

``get_model("dst7")`` or ``get_model("path/to/gear.toml")`` returns the
:class:`~lagesh.models.model.GearModel`; a model once loaded is known by its
name (``[model] name``) for the rest of the process, so results and captions
refer to it by that name (a model sent to a worker process travels as its
source: :func:`lagesh.models.model.shared_model`). Asked for by its path again,
a file edited since is re-read, and one removed is refused. A user file is
compiled when it is opened, so that a bad expression is refused at once,
with the file and the key; a bundled model is compiled on first use.
"""

from __future__ import annotations

import os
import threading
from pathlib import Path

from lagesh.errors import ParameterError
from lagesh.models.closed_form import CLOSED_FORMS
from lagesh.models.model import GearModel, share, shared_model, shared_named
from lagesh.models.modelfile import (
    BUNDLED_NAMES,
    ModelFileError,
    ModelSource,
    bundled_source,
    model_source,
)

#: The bundled models, in the order they are offered.
BUNDLED: tuple[str, ...] = BUNDLED_NAMES

_models: dict[str, GearModel] = {}
_paths: dict[str, str] = {}  # resolved path of a user file → its model's name
_stamps: dict[str, tuple[int, int]] = {}  # resolved path → (mtime ns, size) when read
_lock = threading.RLock()


def _stamp(path: str) -> tuple[int, int]:
    st = os.stat(path)
    return st.st_mtime_ns, st.st_size


def _bundled(name: str) -> GearModel:
    """A bundled model: its file, with its closed form attached as the fast path if it has
    one (:data:`lagesh.models.closed_form.CLOSED_FORMS`)."""
    return shared_model(bundled_source(name), CLOSED_FORMS.get(name))


def get_model(model: str | Path | GearModel) -> GearModel:
    """The model called ``model``, or the model file at that path.

    Raises :class:`~lagesh.errors.ParameterError` for an unknown name and
    :class:`~lagesh.models.modelfile.ModelFileError` for a file that cannot be used.
    """
    if isinstance(model, GearModel):
        return model
    key = str(model)
    with _lock:
        found = _models.get(key)
        if found is not None and key != found.name:
            # Asked for by its path: a file edited or removed since is not served stale.
            resolved = str(Path(key).resolve())
            try:
                stamp = _stamp(resolved)
            except FileNotFoundError:
                raise ModelFileError(f"{key}: no such file (the model file was moved or "
                                     "deleted)") from None
            except OSError as exc:
                raise ModelFileError(f"{key}: the model file can no longer be read "
                                     f"({exc.strerror or exc})") from None
            if _stamps.get(resolved) != stamp:
                return load_model_file(key)
        if found is not None:
            return found
        if key in BUNDLED:
            _models[key] = _bundled(key)
            return _models[key]
        received = shared_named(key)  # a model sent to this (worker) process
        if received is not None:
            return received
        if isinstance(model, Path) or key.endswith(".toml") or "/" in key or Path(key).is_file():
            return load_model_file(key)
    raise ParameterError(f"unknown model {key!r}; allowed: {', '.join(BUNDLED)}, or the path "
                         "of a model file (.toml)")


def load_model_file(path: str | Path, compiled: GearModel | None = None) -> GearModel:
    """Open the model file at ``path``: checked, compiled, and known by its name from now on.

    Opening the same file again re-reads it (an edited file replaces the old
    version). A file whose name is a bundled model's, or another open file's,
    is refused. ``compiled`` is a model of this file already compiled (off the
    GUI thread, say): used as it is when it was made from the file's present
    text, so the file is not compiled twice. The compile runs outside the
    registry's lock: other threads looking up models do not wait for it.
    """
    p = Path(path)
    resolved = str(p.resolve())
    source = model_source(p)
    with _lock:
        _check_name_free(p, resolved, source)
    if compiled is not None and compiled.source.sha256 == source.sha256 \
            and compiled.source.origin == source.origin and compiled._compiled is not None:
        model = compiled
    else:
        model = GearModel(source)
        _ = model.compiled  # compile now: a bad expression is refused here, naming its key
    with _lock:
        _check_name_free(p, resolved, source)  # (another thread may have opened one since)
        _models[source.name] = model
        _paths[resolved] = source.name
        try:
            _stamps[resolved] = _stamp(resolved)
        except OSError:  # pragma: no cover — removed between reading and here
            _stamps.pop(resolved, None)
        _models[str(p)] = model
        _models[resolved] = model
        return share(model)


def _check_name_free(p: Path, resolved: str, source: ModelSource) -> None:
    """Refuse a file whose model name is a bundled model's or another open file's."""
    if source.name in BUNDLED:
        raise ModelFileError(f"{p}: [model] name: {source.name!r} is a bundled model's name; "
                             "give the file's model another name")
    other = _models.get(source.name)
    if other is not None and other.source.origin != str(p) and \
            _paths.get(resolved) != source.name:
        raise ModelFileError(f"{p}: [model] name: {source.name!r} is already the name of "
                             f"{other.source.origin}; give this model another name")


def known_models() -> list[GearModel]:
    """The bundled models and every model file opened so far, each once."""
    seen: dict[str, GearModel] = {}
    for name in BUNDLED:
        seen[name] = get_model(name)
    with _lock:
        for m in _models.values():
            seen.setdefault(m.name, m)
    return list(seen.values())
