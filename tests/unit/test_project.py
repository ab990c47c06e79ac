"""The project file: round trip, every kind of bad file, atomic saving."""

import json
import os

import numpy as np
import pytest

from lagesh import project
from lagesh.errors import LageshInputError, ProjectFileError
from lagesh.models import PARAMETER_NAMES, GearParameters
from lagesh.project import FORMAT, VERSION, Project, load_project, project_from_json, save_project


def odd_parameters() -> GearParameters:
    # every value differs from its default, some are awkward floats
    p = GearParameters()
    return p.replace(**{n: getattr(p, n) * 1.1 + 0.1 for n in PARAMETER_NAMES})


def test_round_trip(tmp_path):
    path = tmp_path / "gear.lagesh.json"
    settings = {"model": "2dof", "stable_region": {"x": "e=-0.1:0.4:501", "method": "routh"},
                "nested": [1, 2.5, None, "ü"]}
    original = Project(odd_parameters(), settings, model="2dof")
    save_project(path, original)
    loaded = load_project(path)
    assert loaded.model == "2dof"
    assert loaded.parameters == original.parameters  # exact floats survive JSON
    assert loaded.settings == settings
    doc = json.loads(path.read_text(encoding="utf-8"))
    assert doc["format"] == FORMAT and doc["version"] == VERSION
    assert doc["model"] == {"name": "2dof"}
    assert set(doc["parameters"]) == set(PARAMETER_NAMES)
    # saving what was loaded gives the same file
    save_project(tmp_path / "again.lagesh.json", loaded)
    assert (tmp_path / "again.lagesh.json").read_text(encoding="utf-8") == path.read_text(encoding="utf-8")


def test_missing_parameters_take_defaults(tmp_path):
    path = tmp_path / "partial.json"
    path.write_text(json.dumps({"format": FORMAT, "version": 1, "parameters": {"V": 120.0, "e": 0.1325}}))
    p = load_project(path)
    assert p.parameters == GearParameters(V=120.0, e=0.1325)
    assert p.settings == {}


def _doc(**changes):
    doc = {"format": FORMAT, "version": VERSION, "parameters": {"V": 50.0}, "settings": {}}
    doc.update(changes)
    return doc


BAD_TEXTS = {
    "empty": "",
    "truncated": '{"format": "lagesh-project", "version": 1, "parameters": {"V": 5',
    "not json": "V = 120\n",
    "nan literal": json.dumps(_doc()).replace("50.0", "NaN"),
}
BAD_DOCS = {
    "list": [1, 2],
    "no format": {"version": 1, "parameters": {}},
    "wrong format": _doc(format="lagesh-map"),
    "future version": _doc(version=VERSION + 1),
    "version zero": _doc(version=0),
    "version string": _doc(version="1"),
    "version bool": _doc(version=True),
    "parameters list": _doc(parameters=[["V", 50.0]]),
    "parameter string": _doc(parameters={"V": "fast"}),
    "parameter bool": _doc(parameters={"V": True}),
    "parameter null": _doc(parameters={"V": None}),
    "parameter out of range": _doc(parameters={"V": 0.0}),
    "parameter negative inertia": _doc(parameters={"Iz": -1.0}),
    "parameter huge": _doc(parameters={"k_psi": 1e400}),
    "unknown parameter": _doc(parameters={"speed": 50.0}),
    "settings list": _doc(settings=[]),
}


@pytest.mark.parametrize("name", list(BAD_TEXTS))
def test_corrupt_files(tmp_path, name):
    path = tmp_path / "bad.json"
    path.write_text(BAD_TEXTS[name], encoding="utf-8")
    with pytest.raises(ProjectFileError) as info:
        load_project(path)
    assert str(path) in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("name", list(BAD_DOCS))
def test_invalid_documents(tmp_path, name):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(BAD_DOCS[name]), encoding="utf-8")
    with pytest.raises(ProjectFileError) as info:
        load_project(path)
    msg = str(info.value)
    assert str(path) in msg and "\n" not in msg
    assert isinstance(info.value, LageshInputError)  # the CLI turns it into exit status 2


def test_messages_say_what_is_wrong(tmp_path):
    def message(doc):
        with pytest.raises(ProjectFileError) as info:
            project_from_json(doc, "f")
        return str(info.value)

    assert "version" in message(_doc(version=VERSION + 1)) and str(VERSION + 1) in message(
        _doc(version=VERSION + 1))
    assert "format" in message(_doc(format="x"))
    m = message(_doc(parameters={"V": 0.0}))
    assert "V" in m and "> 0" in m
    m = message(_doc(parameters={"speed": 1.0}))
    assert "speed" in m and "allowed" in m


def test_unreadable_files(tmp_path):
    with pytest.raises(ProjectFileError, match="no such file"):
        load_project(tmp_path / "missing.json")
    with pytest.raises(ProjectFileError):
        load_project(tmp_path)  # a directory
    binary = tmp_path / "binary.json"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ProjectFileError):
        load_project(binary)


def test_save_leaves_no_temporary_files(tmp_path):
    path = tmp_path / "gear.lagesh.json"
    for k in range(3):
        save_project(path, Project(GearParameters(V=10.0 + k)))
    assert os.listdir(tmp_path) == ["gear.lagesh.json"]
    assert load_project(path).parameters.V == 12.0


def test_failed_save_keeps_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "gear.lagesh.json"
    save_project(path, Project(GearParameters(V=42.0)))
    before = path.read_bytes()

    def broken_replace(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(project.os, "replace", broken_replace)
    with pytest.raises(ProjectFileError, match="cannot be saved"):
        save_project(path, Project(GearParameters(V=7.0)))
    assert path.read_bytes() == before
    assert os.listdir(tmp_path) == ["gear.lagesh.json"]


def test_failed_write_keeps_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "gear.lagesh.json"
    save_project(path, Project(GearParameters(V=42.0)))
    before = path.read_bytes()

    def broken_fsync(fd):
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(project.os, "fsync", broken_fsync)
    with pytest.raises(ProjectFileError):
        save_project(path, Project(GearParameters(V=7.0)))
    assert path.read_bytes() == before
    assert os.listdir(tmp_path) == ["gear.lagesh.json"]


def test_interrupted_save_keeps_the_old_file(tmp_path, monkeypatch):
    # not only OSError: a KeyboardInterrupt mid-write must not leave debris either
    path = tmp_path / "gear.lagesh.json"
    save_project(path, Project(GearParameters(V=42.0)))
    before = path.read_bytes()

    def interrupted(fd):
        raise KeyboardInterrupt

    monkeypatch.setattr(project.os, "fsync", interrupted)
    with pytest.raises(KeyboardInterrupt):
        save_project(path, Project(GearParameters(V=7.0)))
    assert path.read_bytes() == before
    assert os.listdir(tmp_path) == ["gear.lagesh.json"]


def test_save_into_a_missing_folder_is_an_input_error(tmp_path):
    with pytest.raises(ProjectFileError, match="cannot be saved"):
        save_project(tmp_path / "nope" / "gear.json", Project())


def test_array_parameters_cannot_be_saved(tmp_path):
    with pytest.raises(LageshInputError):
        save_project(tmp_path / "grid.json", Project(GearParameters(V=np.array([1.0, 2.0]))))
    assert os.listdir(tmp_path) == []


def test_a_device_a_folder_or_a_huge_file_is_refused_without_reading_it_all(tmp_path):
    from lagesh.project import MAX_PROJECT_BYTES

    with pytest.raises(ProjectFileError, match="not a regular file"):
        load_project("/dev/zero")
    with pytest.raises(ProjectFileError, match="a folder"):
        load_project(tmp_path)
    big = tmp_path / "big.json"
    big.write_bytes(b" " * (MAX_PROJECT_BYTES + 1))
    with pytest.raises(ProjectFileError, match="larger than 10 MB"):
        load_project(big)


def test_deep_nesting_is_refused(tmp_path):
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 50000 + "]" * 50000)
    with pytest.raises(ProjectFileError, match="nested deeper"):
        load_project(deep)
    settings = '{"a":' * 40 + "1" + "}" * 40
    nested = tmp_path / "nested.json"
    nested.write_text('{"format": "lagesh-project", "version": 1, "settings": ' + settings + "}")
    with pytest.raises(ProjectFileError, match="nested deeper"):
        load_project(nested)


@pytest.mark.parametrize("text, kind", [("null", "null"), ("[1, 2]", "an array"), ("3", "a number"),
                                        ('"x"', "a string"), ("false", "false")])
def test_a_file_holding_no_object_is_reported_as_what_it_holds(tmp_path, text, kind):
    f = tmp_path / "p.json"
    f.write_text(text)
    with pytest.raises(ProjectFileError) as info:
        load_project(f)
    msg = str(info.value)
    assert msg.endswith(f"the file holds {kind}") and "not a LaGeSh project" in msg
    assert "nested" not in msg
