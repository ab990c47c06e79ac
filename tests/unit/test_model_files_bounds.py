"""Model files are compiled in bounded time, and every failure is one short line.

A hostile or careless file — huge literals and powers, definitions that grow
exponentially when substituted, arithmetic on comparisons, divisions by zero,
complex values, names that clash with functions, TOML nested thousands deep —
is refused with one :class:`ModelFileError` naming the file and the key, at
most 200 characters, within seconds (exit 2 and one line on the CLI). Large
linear models whose eigenvalues are known by construction compile quickly
and give those eigenvalues.
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from lagesh.cli.main import main
from lagesh.models import ModelFileError, get_model, load_model_file, symbolic
from lagesh.models.expressions import FUNCTIONS
from lagesh.models.model import GearModel
from lagesh.models.modelfile import FUNCTION_NAMES, MAX_MESSAGE, model_source, parse_model_text
from tests.support.constructed import constructed_model

#: Wall-clock limit of one refusal (the issue's "within 10 s"), generous for a loaded machine.
LIMIT = 10.0


def write_model(tmp_path: Path, name: str, equation: str = "-k*psi - c*dpsi + M",
                definitions: str = "", parameters: str = "", text: str | None = None) -> Path:
    """A small model file whose dpsi equation (and optional definitions) are given."""
    path = tmp_path / f"{name}.toml"
    if text is None:
        text = (f'[model]\nname = "{name}"\nstates = ["psi", "dpsi"]\ninput = "M"\n\n'
                '[parameters]\nk = { default = 4 }\nc = { default = 0.1 }\n'
                'Iz = { default = 1 }\n' + parameters + "\n"
                + (f"[definitions]\n{definitions}\n\n" if definitions else "")
                + f'[equations]\npsi = "dpsi"\ndpsi = {json.dumps(f"({equation})/Iz")}\n')
    path.write_text(text)
    return path


def within(limit: float, fn: Callable[[], object]) -> object:
    """What ``fn()`` returns or raises, run in a thread given ``limit`` seconds: a hang
    fails the test instead of stalling it (the thread is a daemon, left behind)."""
    outcome: list[object] = []

    def run() -> None:
        try:
            outcome.append(("value", fn()))
        except BaseException as exc:  # noqa: BLE001 — handed to the test
            outcome.append(("error", exc))

    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    worker.join(limit)
    assert not worker.is_alive(), f"still running after {limit:g} s"
    kind, value = outcome[0]  # type: ignore[misc]
    if kind == "error":
        raise value  # type: ignore[misc]
    return value


def refused(path: Path, key: str, says: str = "") -> str:
    """Asserts the file is refused within LIMIT s, in one short line naming the file and
    the key."""
    with pytest.raises(ModelFileError) as info:
        within(LIMIT, lambda: load_model_file(path))
    text = str(info.value)
    assert len(text) <= MAX_MESSAGE == 200, text
    assert "\n" not in text
    assert str(path) in text and key in text, text
    assert says in text, text
    return text


def cli_refuses(path: Path, capsys: pytest.CaptureFixture[str]) -> str:
    """``lagesh poles --model FILE`` exits 2 with one line on stderr, no traceback."""
    code = main(["poles", "--model", str(path)])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "Traceback" not in err
    assert len(err.strip()) <= MAX_MESSAGE + 30  # the message and the CLI's prefix
    return err


# --- each failure of the issue: refused, short, with its key ---------------------------

# (test id, dpsi equation, extra definitions, the key named, a phrase of the message)
HOSTILE = [
    ("nine-to-nine-to-eight", "-k*psi - c*dpsi + M + 9**9**8*psi", "", "[equations] dpsi",
     "a power of about"),
    ("ten-to-ten-to-ten", "-k*psi - c*dpsi + M + 10**10**10", "", "[equations] dpsi",
     "a power of about"),
    ("two-to-a-million", "-k*psi - c*dpsi + M + 2**(10**6)*psi", "", "[equations] dpsi",
     "a power of about"),
    ("4000-digit-integer", "-k*psi - c*dpsi + M + " + "7" * 4000 + "*psi", "",
     "[equations] dpsi", "digits"),
    ("arithmetic-on-a-comparison", "-k*psi - c*dpsi + M + (psi < 1) + psi", "",
     "[equations] dpsi", "comparisons only inside where"),
    ("function-of-a-comparison", "-k*psi - c*dpsi + M + sin(psi < 1)", "", "[equations] dpsi",
     "comparisons only inside where"),
    ("zero-to-minus-one", "-k*psi - c*dpsi + M + 0**-1*psi", "", "[equations] dpsi",
     "division by zero"),
    ("divided-by-zero", "-k*psi - c*dpsi + M + psi/(Iz-Iz)", "", "[equations] dpsi",
     "division by zero"),
    ("log-of-zero", "-k*psi - c*dpsi + M + 0*psi*log(0)", "", "[equations] dpsi",
     "division by zero"),
    ("sqrt-of-minus-one", "-k*psi - c*dpsi + M + sqrt(-1)*psi", "", "[equations] dpsi",
     "complex"),
    ("log-of-minus-one", "-k*psi - c*dpsi + M + log(-1)*psi", "", "[equations] dpsi",
     "complex"),
    ("cube-root-of-minus-8", "-k*psi - c*dpsi + M + (-8)**(1/3)*psi", "", "[equations] dpsi",
     "complex"),
    ("5000-minus-signs", "-k*psi - c*dpsi + M + " + "-" * 5000 + "psi", "", "[equations] dpsi",
     "nested too deeply"),
    ("huge-symbolic-power", "-k*psi - c*dpsi + M + (1 + psi)**100000", "", "[equations] dpsi",
     "powers up to 64"),
    ("huge-product", "-k*psi - c*dpsi + M + 1e200*1e200*psi", "", "[equations] dpsi",
     "a number beyond"),
    ("not-finite-at-the-defaults", "-k*psi - c*dpsi + M + exp(1000*Iz)", "", "[equations] dpsi",
     "not finite at the defaults"),
    ("nan-at-the-defaults", "-k*psi - c*dpsi + M + sqrt(psi - 1)", "", "[equations] dpsi",
     "not finite at the defaults"),
    ("derivative-not-finite", "-k*psi - c*dpsi + M + sqrt(abs(psi))", "",
     "[equations] dpsi (its derivative by psi)", "not finite"),
]


@pytest.mark.parametrize(("name", "equation", "definitions", "key", "says"), HOSTILE,
                         ids=[h[0] for h in HOSTILE])
def test_a_hostile_expression_is_one_short_refusal(tmp_path, capsys, name, equation,
                                                   definitions, key, says):
    path = write_model(tmp_path, name, equation, definitions)
    refused(path, key, says)
    err = cli_refuses(path, capsys)
    assert key in err


def test_definitions_that_grow_exponentially_are_refused_by_their_tree_size(tmp_path, capsys):
    """a_{k+1} = a_k*a_k + a_k (a_k**2 + a_k to sympy): small as a DAG, about 6·2^k nodes
    as a tree. 60 levels would take forever to expand; the size is counted on the DAG and
    the first too-large key named."""
    defs = ['a0 = "psi + 1"'] + [f'a{k} = "a{k - 1}*a{k - 1} + a{k - 1}"' for k in range(1, 60)]
    path = write_model(tmp_path, "nested", "-k*psi - c*dpsi + M + a59", "\n".join(defs))
    text = refused(path, "[definitions] a", "nodes with the definitions substituted")
    key = text.split("[definitions] ")[1].split(":")[0]
    assert 12 <= int(key[1:]) <= 15  # 6·2^k nodes pass 100 000 there
    cli_refuses(path, capsys)


def test_ten_nested_definitions_of_the_issue_compile_or_are_refused_quickly(tmp_path):
    """The issue's case (10 levels, 71 s then): now either compiled or refused, fast."""
    defs = ['a0 = "psi*psi + psi"'] + [f'a{k} = "a{k - 1}*a{k - 1} + a{k - 1}"'
                                       for k in range(1, 10)]
    path = write_model(tmp_path, "nested10", "-k*psi - c*dpsi + M + 1e-9*a9", "\n".join(defs))
    model = within(LIMIT, lambda: load_model_file(path))
    psi, a = 0.01, 0.01 * 0.01 + 0.01
    for _ in range(9):
        a = a * a + a
    expected = -4.0 * psi + 1e-9 * a
    assert model.compiled.rhs_scalar(psi, 0.0, 4.0, 0.1, 1.0, 0.0)[1] == pytest.approx(expected,
                                                                                  rel=1e-12)


def test_deeply_nested_toml_is_one_short_refusal(tmp_path, capsys):
    path = tmp_path / "deep.toml"
    path.write_text('[model]\nname = "deep"\nstates = ["psi"]\nx = ' + "[" * 100_000
                    + "]" * 100_000 + "\n")
    text = refused(path, "not valid TOML", "nested too deeply")
    assert "Traceback" not in text
    path2 = tmp_path / "deep2.toml"
    path2.write_text('[model]\nname = "deep2"\nx = ' + "{a = " * 50_000 + "1" + "}" * 50_000)
    refused(path2, "not valid TOML")
    cli_refuses(path, capsys)


@pytest.mark.parametrize("name", ["sin", "where", "pi", "E", "I", "t", "exp"])
def test_a_name_that_clashes_with_a_function_or_constant_is_refused(tmp_path, capsys, name):
    path = write_model(tmp_path, f"clash-{name}", f"-k*psi - c*dpsi + M + {name}",
                       parameters=f"{name} = {{ default = 1 }}\n")
    refused(path, f"[parameters] {name}", "not a usable name")
    cli_refuses(path, capsys)


def test_every_function_name_is_reserved():
    assert set(FUNCTION_NAMES) == set(FUNCTIONS)


def test_no_name_can_shadow_the_generated_code(tmp_path):
    """Names numpy's generated code uses (select, where's numpy.where, x0 of CSE, math)
    are usable model names: every symbol is printed under a name of its own."""
    text = ('[model]\nname = "shadow"\nstates = ["x0", "select"]\n\n[parameters]\n'
            'numpy = { default = 4 }\nmath = { default = 0.5 }\nx1 = { default = 2 }\n\n'
            '[equations]\nx0 = "select"\n'
            'select = "-numpy*x0 - math*select + where(x0 < x1, sin(x0), cos(x0)*x1)"\n')
    path = tmp_path / "shadow.toml"
    path.write_text(text)
    model = load_model_file(path)
    c = model.compiled
    x0, sel, numpy_, math_, x1 = 0.3, -0.2, 4.0, 0.5, 2.0
    f = [float(v) for v in c.rhs(x0, sel, numpy_, math_, x1, 0.0)]
    assert f == pytest.approx([sel, -numpy_ * x0 - math_ * sel + np.sin(x0)], rel=1e-14)
    assert list(c.rhs_scalar(x0, sel, numpy_, math_, x1, 0.0)) == pytest.approx(f, rel=1e-14)


def test_a_long_message_is_cut_but_keeps_the_file_and_the_key(tmp_path):
    names = " ".join(f"p{k:03d}" for k in range(300))
    err = ModelFileError(f"{tmp_path}/m.toml: [equations] dpsi: unknown name; allowed: {names}")
    assert len(str(err)) == MAX_MESSAGE and str(err).endswith("…")
    assert str(err).startswith(f"{tmp_path}/m.toml: [equations] dpsi: unknown name")
    # An unknown name in a file with many parameters: short too.
    params = "".join(f"q{k} = {{ default = 1 }}\n" for k in range(200))
    uses = " + ".join(f"q{k}*psi" for k in range(200))
    path = write_model(tmp_path, "many", f"-k*psi - c*dpsi + M + {uses} + nope", parameters=params)
    refused(path, "[equations] dpsi", "unknown name 'nope'")


def test_the_time_budget_refuses_naming_the_step(tmp_path):
    path = write_model(tmp_path, "slow")
    source = model_source(path)
    with pytest.raises(ModelFileError) as info:
        symbolic.compile_model(source, budget=0.0)
    text = str(info.value)
    assert "compiling took longer than 0 s" in text and str(path) in text
    assert "[equations] psi" in text or "[definitions]" in text
    assert len(text) <= MAX_MESSAGE


def test_an_unexpected_exception_inside_sympy_is_a_model_file_error(tmp_path, monkeypatch):
    path = write_model(tmp_path, "boom")
    source = model_source(path)

    def explode(*args, **kwargs):
        raise KeyError("ComplexInfinity " * 50)

    monkeypatch.setattr(symbolic, "generate", explode)
    with pytest.raises(ModelFileError) as info:
        symbolic.compile_model(source)
    text = str(info.value)
    assert "cannot be compiled (KeyError" in text and "generated code" in text
    assert len(text) <= MAX_MESSAGE


# --- compiling as a generator (for the GUI) --------------------------------------------


def test_iter_compile_yields_progress_and_sets_the_cached_model(tmp_path):
    model = GearModel(model_source(write_model(tmp_path, "steps")))
    steps = model.iter_compile()
    fractions = []
    with pytest.raises(StopIteration) as stop:
        while True:
            fractions.append(next(steps))
    assert stop.value.value is model.compiled is model._compiled
    assert fractions == sorted(fractions) and 0 <= fractions[0] and fractions[-1] == 1.0
    assert len(fractions) >= 5
    # Compiled already: nothing more to do.
    assert list(model.iter_compile()) == []


def test_closing_iter_compile_cancels(tmp_path):
    model = GearModel(model_source(write_model(tmp_path, "cancel")))
    steps = model.iter_compile()
    next(steps)
    steps.close()
    assert model._compiled is None


def test_the_bundled_models_keep_their_symbolic_characteristic_polynomial():
    for name in ("1dof", "2dof", "dst5", "dst7", "1dof-friction", "2dof-friction"):
        c = get_model(name).compiled
        assert c.charpoly is not None and c.small, name


# --- large linear models with known eigenvalues ----------------------------------------


def test_the_symbolic_characteristic_polynomial_is_not_attempted_for_a_large_model(
        tmp_path, monkeypatch):
    path = constructed_model(10).write(tmp_path)

    def refuse(*args, **kwargs):  # Berkowitz must not even start
        raise AssertionError("charpoly attempted")

    monkeypatch.setattr("sympy.Matrix.charpoly", refuse)
    c = symbolic.compile_model(parse_model_text(path.read_text(), str(path)))
    assert c.charpoly is None and not c.small


def test_a_small_but_dense_model_skips_the_symbolic_characteristic_polynomial(
        tmp_path, monkeypatch):
    """6 states, every Jacobian entry non-constant: det(sI − J) expands to 720 terms
    (Berkowitz + expand would take minutes at 7-8 states): skipped before it starts."""
    states = [f"q{k}" for k in range(6)]
    total = " + ".join(states)
    text = ('[model]\nname = "dense6"\nstates = [' + ", ".join(f'"{q}"' for q in states)
            + ']\n\n[parameters]\ng = { default = 0.1 }\n\n[equations]\n'
            + "".join(f'{q} = "-{q} + g*sin({total})*{q}"\n' for q in states))
    path = tmp_path / "dense6.toml"
    path.write_text(text)

    def refuse(*args, **kwargs):
        raise AssertionError("charpoly attempted")

    monkeypatch.setattr("sympy.Matrix.charpoly", refuse)
    c = symbolic.compile_model(parse_model_text(text, str(path)))
    assert c.charpoly is None and c.jacobian_sparsity.all()


def _poles(path: Path, capsys: pytest.CaptureFixture[str]) -> np.ndarray:
    assert main(["poles", "--model", str(path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    found = _find_poles(doc)
    return np.array([complex(re, im) for re, im in found])


def _find_poles(doc: object) -> list[tuple[float, float]]:
    """The poles in ``lagesh poles --json``'s output (a list of {re, im} or [re, im])."""
    if isinstance(doc, dict):
        for key in ("poles", "eigenvalues"):
            if key in doc and isinstance(doc[key], list):
                out = []
                for p in doc[key]:
                    if isinstance(p, dict):
                        out.append((float(p.get("re", p.get("real"))),
                                    float(p.get("im", p.get("imag")))))
                    else:
                        out.append((float(p[0]), float(p[1])))
                return out
        for v in doc.values():
            found = _find_poles(v)
            if found:
                return found
    if isinstance(doc, list):
        for v in doc:
            found = _find_poles(v)
            if found:
                return found
    return []


def _matches(found: np.ndarray, known: np.ndarray) -> None:
    assert len(found) == len(known)
    for lam in known:
        err = np.min(np.abs(found - lam))
        assert err <= 1e-8 * abs(lam), (lam, err)


@pytest.mark.parametrize("n", [10, 20])
def test_a_constructed_linear_model_compiles_and_gives_its_known_poles(tmp_path, capsys, n):
    cm = constructed_model(n)
    path = cm.write(tmp_path)
    start = time.perf_counter()
    found = _poles(path, capsys)
    assert time.perf_counter() - start < 30
    _matches(found, cm.eigenvalues(50.0, 0.1))


@pytest.mark.slow
def test_a_40_state_linear_model_compiles_and_gives_its_known_poles(tmp_path, capsys):
    cm = constructed_model(40)
    path = cm.write(tmp_path)
    _matches(_poles(path, capsys), cm.eigenvalues(50.0, 0.1))


def test_a_40_state_linear_model_compiles_and_poles_finish_in_seconds(tmp_path):
    """The issue's target: compile + ``lagesh poles`` of a 40-state file < 5 s. Checked as
    a fresh process (imports included) against a generous 20 s: a shared, loaded machine
    must not make it flaky; the number measured is in the README."""
    cm = constructed_model(40)
    path = cm.write(tmp_path)
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "lagesh", "poles", "--model", str(path),
                           "--json"], capture_output=True, text=True, timeout=60, check=False)
    elapsed = time.perf_counter() - start
    assert proc.returncode == 0, proc.stderr
    assert elapsed < 20, f"{elapsed:.1f} s"
    found = np.array([complex(re, im) for re, im in _find_poles(json.loads(proc.stdout))])
    _matches(found, cm.eigenvalues(50.0, 0.1))


@pytest.mark.parametrize("name", ["1dof", "dst7", "1dof-friction", "2dof-friction"])
def test_the_dag_printer_computes_what_lambdify_computes(name):
    """The code printed for large models (one variable per shared node) gives the numbers
    sympy.lambdify's code gives, on numpy grids and on floats, Piecewise included."""
    model = get_model(name)
    c = model.compiled
    args = c._args()
    exprs = [c.expressions[s] for s in c.states] + list(c.jacobian_expressions)
    rng = np.random.default_rng(5)
    n = model.n_states
    x = [rng.uniform(-0.3, 0.3, 50) for _ in range(n)]
    p = [np.full(50, s.default) * rng.uniform(0.5, 2.0, 50) for s in model.parameters]
    values = [*x, *p, rng.uniform(-1, 1, 50)]
    for modules in ("numpy", "math"):
        dag = symbolic.generate(args, exprs, modules, small=False)
        assert "_t" in dag.source  # shared nodes computed once
        ref = symbolic.generate(args, exprs, modules, small=True)
        if modules == "numpy":
            got = np.array([np.broadcast_to(v, (50,)) for v in dag(*values)], dtype=float)
            want = np.array([np.broadcast_to(v, (50,)) for v in ref(*values)], dtype=float)
        else:
            got = np.array([dag(*[float(v[k]) for v in values]) for k in range(50)], dtype=float)
            want = np.array([ref(*[float(v[k]) for v in values]) for k in range(50)], dtype=float)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())


def test_a_model_compiled_off_the_registry_is_registered_without_compiling_again(
        tmp_path, monkeypatch):
    from lagesh.models import symbolic
    from lagesh.models.model import GearModel
    from lagesh.models.modelfile import model_source
    from lagesh.models.registry import get_model, load_model_file

    path = constructed_model(10, seed=3, name="precompiled10").write(tmp_path)
    trial = GearModel(model_source(path))
    _ = trial.compiled
    calls = []
    real = symbolic.iter_compile_model

    def counted(source, *args, **kwargs):
        calls.append(source)
        return (yield from real(source, *args, **kwargs))

    monkeypatch.setattr(symbolic, "iter_compile_model", counted)
    model = load_model_file(path, compiled=trial)
    assert model is trial and calls == [] and get_model("precompiled10") is trial
    # The file edited since the trial compile: compiled again, from its present text.
    path.write_text(path.read_text().replace("constructed linear", "edited linear"))
    again = load_model_file(path, compiled=trial)
    assert again is not trial and len(calls) == 1 and "edited" in again.title


def test_generated_code_is_checked_to_hold_only_the_printers_vocabulary():
    """What the printers compile is refused unless its syntax tree is theirs: one function
    of _a<k>, generated names, numbers, arithmetic and calls of printed names — never a
    string, an attribute, an import, a lambda, a subscript or another name."""
    from lagesh.models.symbolic import check_generated

    ok = "def _generated(_a0, _a1):\n    _t0 = (_a0*_a1)\n    return [_f_sin(_t0) + -1.5e-3]\n"
    check_generated(ok)
    for bad in ("def _generated(_a0):\n    return [__import__('os')]\n",
                "def _generated(_a0):\n    return [_a0.__class__]\n",
                "def _generated(_a0):\n    return [open]\n",
                "def _generated(_a0):\n    import os\n    return [_a0]\n",
                "def _generated(_a0):\n    return [(lambda: _a0)()]\n",
                "def _generated(_a0):\n    return [_a0[0]]\n",
                "def _generated(_a0, _a1=print):\n    return [_a0]\n",
                "def _lambdifygenerated(_a0):\n    _f_sin = _a0\n    return [_f_sin]\n",
                "def _generated(_a0):\n    return [logical_or.__class__]\n",
                "def _generated(_a0):\n    return [_f_sin(_a0, key=1)]\n",
                "_a0 = 1\n"):
        with pytest.raises(ModelFileError, match="never writes"):
            check_generated(bad)
