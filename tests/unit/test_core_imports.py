"""The core (lagesh.models, lagesh.analysis) runs with the GUI stack missing.

STYLE.md: "A test suite for the core that runs with PySide6 uninstalled
proves it." Each test runs a fresh interpreter whose import system refuses
PySide6, superqt, lagesh.gui and matplotlib.pyplot, as if not installed.
"""

import subprocess
import sys
import textwrap

import pytest

BLOCKER = textwrap.dedent(
    """
    import importlib.abc
    import sys

    BLOCKED = ("PySide6", "shiboken6", "superqt", "lagesh.gui", "matplotlib.pyplot")

    class Refuse(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if any(name == b or name.startswith(b + ".") for b in BLOCKED):
                raise ModuleNotFoundError(f"No module named {name!r} (blocked by the test)")
            return None

    def block():
        for name in list(sys.modules):
            if any(name == b or name.startswith(b + ".") for b in BLOCKED):
                del sys.modules[name]
        sys.meta_path.insert(0, Refuse())
    """
)


def run_python(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", BLOCKER + textwrap.dedent(code)],
                          capture_output=True, text=True, timeout=120, check=False)


def test_blocker_works():
    proc = run_python("""
        block()
        try:
            import matplotlib.pyplot
        except ModuleNotFoundError:
            print("refused")
    """)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "refused"


def test_maps_run_without_gui_or_pyplot():
    proc = run_python("""
        block()
        import lagesh.models
        import lagesh.analysis
        from lagesh.analysis.stability.maps import GridAxis, stability_map
        from lagesh.analysis.dynamics.simulation import simulate
        from lagesh.models import GearParameters, get_model
        x, y = GridAxis("e", -0.1, 0.4, 26), GridAxis("V", 1.0, 200.0, 20)
        for model in map(get_model, ("1dof", "2dof")):
            a = stability_map(model, GearParameters(Fz=10000.0), x, y, "routh")
            b = stability_map(model, GearParameters(Fz=10000.0), x, y, "eigen")
            assert (a.stable == b.stable).all()
            simulate(model, GearParameters(), t_end=0.05, nonlinear=True)
        # not even matplotlib itself was needed
        loaded = [m for m in sys.modules if m.split(".")[0] in ("matplotlib", "PySide6", "superqt")]
        assert not loaded, loaded
        print("ok", round(a.stable_percent, 3))
    """)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("ok")


def test_every_core_module_imports_without_gui_or_pyplot():
    # Importing the core loads neither pyplot nor python-control (which
    # imports pyplot itself and is loaded only when a design needs it).
    proc = run_python("""
        block()
        import importlib
        import pkgutil
        import lagesh.analysis
        import lagesh.models
        names = []
        for pkg in (lagesh.models, lagesh.analysis):
            for info in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
                importlib.import_module(info.name)
                names.append(info.name)
        assert "lagesh.analysis.control.designs" in names and "lagesh.models.model" in names
        assert not [m for m in sys.modules if m.split(".")[0] in ("PySide6", "superqt")]
        assert "lagesh.gui" not in sys.modules
        assert "control" not in sys.modules and "matplotlib" not in sys.modules
        # python-control's own pyplot import is not lagesh's: let it load for the design.
        sys.meta_path.pop(0)
        from lagesh.analysis.control.designs import design_lqr
        from lagesh.models import GearParameters, get_model
        assert design_lqr(get_model("1dof"), GearParameters(e=0.1325, V=120.0)).closed_loop_stable
        print("ok", len(names))
    """)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("ok")


@pytest.mark.parametrize("argv", [["--help"], ["poles", "--json"], ["critical", "--json"]])
def test_light_commands_import_no_plotting_integrators_or_control(argv):
    """The parser and the light commands import only what they use (start-up time)."""
    code = textwrap.dedent(f"""
        import contextlib, io, sys
        from lagesh.cli.main import main
        with contextlib.redirect_stdout(io.StringIO()):
            try:
                main({argv!r})
            except SystemExit:
                pass
        heavy = ("matplotlib", "scipy.integrate", "scipy.optimize", "control", "sympy",
                 "PySide6", "concurrent.futures")
        print(sorted(m for m in sys.modules if m.startswith(heavy)))
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"
