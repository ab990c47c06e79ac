"""A new user's findings (issue 18), each run again as written: the right answer or a
one-line refusal with exit 2 — extreme controller inputs, corrupt project files, the
mode of saved files, the --bistable-lines default."""

from __future__ import annotations

import ast
import inspect
import json
import math
import os
import re
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from lagesh.analysis.control.designs import MAX_SIMULATED_HZ
from lagesh.analysis.dynamics.bistable_settings import BISTABLE_LINES
from lagesh.cli.main import main
from lagesh.errors import ProjectFileError
from lagesh.project import MAX_PROJECT_DEPTH, Project, load_project, save_project


def run(capsys, *argv: str) -> tuple[int, str, str]:
    try:
        code = main(list(argv))
    except SystemExit as exc:  # argparse errors
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def refused(capsys, *argv: str) -> str:
    """The one line a refused command prints (exit 2, nothing on stdout)."""
    code, out, err = run(capsys, *argv)
    assert code == 2, (out, err)
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert not re.search(r"\bnan\b", err, re.IGNORECASE)
    return lines[0]


# --- controllers: gains beyond what the analysis handles -----------------------------


def test_pid_with_an_absurd_gain_is_refused_naming_the_range(capsys):
    line = refused(capsys, "pid", "--kp", "1e300")
    assert "kp = 1e+300 Nm/rad; allowed: |kp| ≤ 1e+09 Nm/rad" in line


@pytest.mark.parametrize(("argv", "says"), [
    (["pid", "--ki", "1e12"], "allowed: |ki| ≤ 1e+09 Nm/(rad s)"),
    (["pid", "--kd=-1e10"], "allowed: |kd| ≤ 1e+09 Nm s/rad"),
    (["pid", "--tf", "1e-300"], "allowed: |kd/tf| ≤ 1e+09 Nm/rad"),
    # in range, but the closed loop oscillates faster than the 0.5 ms samples resolve
    (["pid", "--kp", "1e8"], f"resolves modes up to {MAX_SIMULATED_HZ:g} Hz"),
    (["pid", "--tf", "1e-5"], "follows poles up to |p| = 20000 1/s"),
    (["lqr", "--r", "1e-300"], "allowed: 1e-12 ≤ R ≤ 1e+12"),
    (["lqr", "--r", "1e-12"], "stay within it (a larger R or smaller Q)"),
    (["lqr", "--q", "1e300,1,1"], "allowed: 0 ≤ each entry ≤ 1e+12"),
    (["place", "--poles=-1e5,-2e5,-3e5"], "stay within it (slower poles)"),
    (["place", "--poles=-50+1e5j,-50-1e5j,-400"], "resolves modes up to 1000 Hz"),
    (["compare", "--kp", "1e300"], "allowed: |kp| ≤ 1e+09 Nm/rad"),
    (["compare", "--kp", "1e8"], "the PID closed loop has a mode at 1593 Hz"),
    (["map", "--x", "e=0:0.3:5", "--y", "V=1:100:5", "--controller", "pid", "--kp", "1e300"],
     "allowed: |kp| ≤ 1e+09 Nm/rad"),
    (["map", "--x", "e=0:0.3:5", "--y", "V=1:100:5", "--controller", "lqr", "--q",
      "1e15,1,1"], "allowed: 0 ≤ each entry ≤ 1e+12"),
])
def test_extreme_controller_inputs_are_refused_in_one_line(capsys, argv, says):
    assert says in refused(capsys, *argv)


def test_a_plant_too_fast_to_simulate_is_named_as_the_plant(capsys):
    line = refused(capsys, "pid", "--set", "e=1e300")
    assert "the gear at this operating point already has a pole" in line


@pytest.mark.parametrize("command", ["pid", "lqr", "place", "compare"])
@pytest.mark.parametrize("point", ["e=1e305", "Iz=1e-320"])
def test_a_plant_with_infinite_matrices_is_refused_not_a_traceback(capsys, command, point):
    assert "state matrices at this operating point are not finite" in refused(
        capsys, command, "--set", point)


def test_the_envelope_runs_without_a_method_given(capsys):
    code, out, err = run(capsys, "map", "--x", "Fz=0:50000:21", "--y", "V=1:200:20", "--set",
                         "e=0.1325", "--set", "V=120", "--controller", "lqr", "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["method"] == "routh" and 0 < doc["stable_percent"] <= 100


def test_the_largest_accepted_gain_gives_finite_figures(capsys):
    code, out, err = run(capsys, "pid", "--kp", "1e7", "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["closed_loop_stable"] is True
    assert math.isfinite(doc["peak_moment"]) and doc["peak_moment"] == pytest.approx(1e6)
    assert 0 < doc["shimmy_frequency_hz"] < MAX_SIMULATED_HZ


def test_a_diverging_run_prints_its_peak_moment_to_a_few_digits(capsys):
    code, out, err = run(capsys, "pid", "--kp=-1e6", "--moment-limit", "1e12")
    assert code == 0, err
    assert "UNSTABLE" in out
    moments = re.findall(r"(?:peak moment|commanded peak) (\S+) Nm", out)
    assert len(moments) == 2
    for m in moments:
        assert float(m) > 1e6 and len(m.replace("-", "")) <= 10, out  # e.g. 7.071e+08


# --- project files ---------------------------------------------------------------


def _project_text(value: str) -> str:
    return '{"format": "lagesh-project", "version": 2, "parameters": {"e": ' + value + "}}"


@pytest.mark.parametrize("digits", [5000, 4000, 400])
def test_a_project_holding_a_huge_integer_is_an_invalid_project(tmp_path, capsys, digits):
    f = tmp_path / "big.lagesh.json"
    f.write_text(_project_text("1" * digits))
    with pytest.raises(ProjectFileError, match=f"an integer of {digits:,} digits; not a valid "
                                               "LaGeSh project"):
        load_project(f)
    assert "digits" in refused(capsys, "poles", "--params", str(f))


def test_integers_a_project_really_holds_still_read(tmp_path):
    f = tmp_path / "ok.lagesh.json"
    f.write_text(_project_text("-123456789012345678901234567890"))
    assert load_project(f).parameters.scalar_dict()["e"] == pytest.approx(-1.2345678901e29)


@pytest.mark.parametrize("text", ["null", "[]", "3", '"x"'])
def test_a_project_holding_no_object_says_so(tmp_path, capsys, text):
    f = tmp_path / "null.lagesh.json"
    f.write_text(text)
    line = refused(capsys, "poles", "--params", str(f))
    assert "the top level must be an object" in line
    assert "nested" not in line


def test_a_deep_project_is_still_reported_as_deep(tmp_path):
    f = tmp_path / "deep.lagesh.json"
    f.write_text("[" * (MAX_PROJECT_DEPTH + 5) + "]" * (MAX_PROJECT_DEPTH + 5))
    with pytest.raises(ProjectFileError, match=f"nested deeper than {MAX_PROJECT_DEPTH} levels"):
        load_project(f)


# --- saved files get the usual permissions ------------------------------------------


@pytest.fixture
def umask():
    """Set the process's umask for one test and restore it after."""
    saved = os.umask(0o022)
    yield lambda m: os.umask(m)
    os.umask(saved)


def _mode(p: Path) -> int:
    return stat.S_IMODE(p.stat().st_mode)


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002])
def test_csv_and_project_files_get_0666_less_the_umask(tmp_path, capsys, umask, mask):
    umask(mask)
    csv = tmp_path / "m.csv"
    code, _, err = run(capsys, "map", "--x", "e=0:0.3:5", "--y", "V=1:100:5", "--csv", str(csv))
    assert code == 0, err
    assert csv.read_text().startswith("e,V,stable")
    assert _mode(csv) == 0o666 & ~mask
    proj = tmp_path / "p.lagesh.json"
    save_project(proj, Project())
    assert _mode(proj) == 0o666 & ~mask
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_an_existing_file_keeps_its_mode_when_overwritten(tmp_path, capsys, umask):
    umask(0o022)
    csv = tmp_path / "m.csv"
    csv.write_text("old\n")
    csv.chmod(0o640)
    code, _, err = run(capsys, "map", "--x", "e=0:0.3:5", "--y", "V=1:100:5", "--csv", str(csv))
    assert code == 0, err
    assert _mode(csv) == 0o640 and csv.read_text() != "old\n"


def test_the_mode_is_right_in_a_fresh_process_too(tmp_path):
    out = tmp_path / "m.csv"
    script = (f'umask 022 && exec "{sys.executable}" -m lagesh map --x e=0:0.3:5 '
              f'--y V=1:100:5 --csv "{out}"')
    subprocess.run(["sh", "-c", script], check=True, capture_output=True)
    assert _mode(out) == 0o644


# --- one source for the --bistable-lines default --------------------------------------


def test_map_help_states_the_bistable_lines_default_the_search_uses(capsys):
    from lagesh.analysis.dynamics.bistable import iter_bistable_region

    assert inspect.signature(iter_bistable_region).parameters["lines"].default == BISTABLE_LINES
    code, out, _ = run(capsys, "map", "--help")
    assert code == 0
    text = " ".join(out.split())
    assert f"continuations of --bistable (default {BISTABLE_LINES}; 2 to 201)" in text


# --- docstrings name what exists ----------------------------------------------------

SRC = Path(__file__).resolve().parents[2] / "src"
ROLE = re.compile(r":(?:mod|func|class|meth|data|attr|exc):`~?(lagesh(?:\.\w+)+)`")


def _defined(tree: ast.AST) -> dict[str, ast.AST]:
    """Names a module (or class body) defines: functions, classes, assignments, imports."""
    out: dict[str, ast.AST] = {}
    for node in getattr(tree, "body", []):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            out[node.name] = node
        elif isinstance(node, ast.Assign):
            out.update({t.id: node for t in node.targets if isinstance(t, ast.Name)})
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            out[node.target.id] = node
        elif isinstance(node, ast.ImportFrom):
            out.update({a.asname or a.name: ast.ImportFrom(node.module, [a], node.level)
                        for a in node.names})
        elif isinstance(node, ast.Import):
            out.update({(a.asname or a.name).split(".")[0]: node for a in node.names})
        elif isinstance(node, (ast.If, ast.Try)):
            out.update(_defined(node))
    return out


def _resolves(ref: str) -> bool:
    parts = ref.split(".")
    for k in range(len(parts), 0, -1):
        base = SRC.joinpath(*parts[:k])
        path = base / "__init__.py" if base.is_dir() else base.with_suffix(".py")
        if path.is_file():
            node: ast.AST = ast.parse(path.read_text(encoding="utf-8"))
            rest = parts[k:]
            for j, name in enumerate(rest):
                found = _defined(node).get(name)
                if found is None:
                    return False
                if isinstance(found, ast.ImportFrom) and found.module and found.level == 0:
                    # re-exported: look it up where it comes from
                    return _resolves(".".join([found.module, found.names[0].name, *rest[j + 1:]]))
                node = found
            return True
    return False


def test_every_docstring_reference_to_lagesh_names_something_that_exists():
    missing = []
    for f in sorted((SRC / "lagesh").rglob("*.py")):
        for i, line in enumerate(f.read_text(encoding="utf-8").splitlines(), 1):
            missing += [f"{f.relative_to(SRC)}:{i}: {ref}" for ref in ROLE.findall(line)
                        if not _resolves(ref)]
    assert missing == []


@pytest.mark.parametrize("ref", ["lagesh.models.nonlinear", "lagesh.plotting.draw_envelope",
                                 "lagesh.analysis.control.ControllerSettings"])
def test_the_reference_check_catches_the_names_found_wrong(ref):
    assert not _resolves(ref)
    assert _resolves("lagesh.analysis.control.settings.ControllerSettings")
    assert _resolves("lagesh.models.model.GearModel.scalar_rhs")


# --- the README ------------------------------------------------------------------

README = (SRC.parent / "README.md").read_text(encoding="utf-8")


def test_readme_points_to_no_document_outside_the_repository():
    for pointer in ("DESIGN.md", "STYLE.md", "../shared", "shared/"):
        assert pointer not in README


def test_readme_names_the_map_csv_columns_the_file_has(tmp_path, capsys):
    csv = tmp_path / "m.csv"
    code, _, err = run(capsys, "map", "--x", "e=0:0.3:3", "--y", "V=1:100:2", "--csv", str(csv))
    assert code == 0, err
    assert csv.read_text().splitlines()[0] == "e,V,stable,unstable_roots"
    assert "`e,V,stable,unstable_roots` for the map above" in README
    assert "`x, y, stable" not in README
    code, _, err = run(capsys, "map", "--x", "e=0:0.3:3", "--y", "V=1:100:2", "--method", "eigen",
                       "--csv", str(csv))
    assert csv.read_text().splitlines()[0] == "e,V,stable,unstable_roots,max_real"


def test_readme_states_the_model_file_rules():
    from lagesh.models.modelfile import MAX_MODEL_BYTES, MAX_NAMES, MAX_STATES, SECTIONS

    section = README.split("**Writing a model file.**")[1].split("The bundled models")[0]
    for rule in ("**exclusive** bounds", "**Every parameter must be used**", "**`[equilibrium]`**",
                 "each must be used by an equation or a later", "every name must be distinct",
                 f"1 to {MAX_STATES} names", f"at most {MAX_NAMES}",
                 f"{MAX_MODEL_BYTES:,} bytes", *(f"[{s}]" for s in SECTIONS)):
        assert rule in section, rule


@pytest.mark.parametrize("command", ["pid --kp 1e300", "pid --kp 1e8"])
def test_readme_refusal_examples_print_what_the_readme_says(capsys, command):
    shown = README.split(f"$ .venv/bin/lagesh {command}\n")[1].splitlines()[0]
    assert refused(capsys, *command.split()) == shown
