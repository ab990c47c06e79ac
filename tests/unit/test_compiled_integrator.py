"""The compiled DOP853 and the model kernels: scipy's integrator step for step, the math path's
values, the cache folder's files checked on load."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import scipy.integrate

from lagesh.analysis.dynamics.shooting import Flow, NoConvergence
from lagesh.analysis.integration import compiled
from lagesh.models import get_model, load_model_file
from lagesh.models import kernels as K


def _args(model, params):
    return [float(v) for v in params.as_dict(list(model.parameter_names)).values()]


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("LAGESH_CACHE_DIR", str(tmp_path))
    return tmp_path / "kernels"


@pytest.mark.parametrize("name", ["1dof", "dst7", "1dof-friction"])
def test_kernels_equal_the_math_path(name):
    m = get_model(name)
    c = m.compiled
    a = _args(m, m.defaults())
    rng = np.random.default_rng(3)
    f, parts = K.rhs_kernel(c), K.flow_kernel(c, ("V", "Fz"))
    ref_parts = c.flow_parts(("V", "Fz"))
    n = m.n_states
    for _ in range(20):
        x = rng.normal(scale=0.05, size=n)
        out = np.empty(n)
        f(x, np.array([*a, 0.0]), out)
        np.testing.assert_allclose(out, c.rhs_scalar(*x, *a, 0.0), rtol=1e-13, atol=1e-12)
        out = np.empty(n + n * n + 2 * n)
        parts(x, np.array([*a, 0.0]), out)
        np.testing.assert_allclose(out, ref_parts(*x, *a, 0.0), rtol=1e-13, atol=1e-12)


@pytest.mark.parametrize("name,V", [("1dof", 60.0), ("dst7", 40.0), ("1dof-friction", 100.0)])
def test_dop853_takes_scipys_steps(name, V):
    """Plain integration over 0.2 s: the same number of right-hand-side calls as scipy's
    DOP853 (so the same steps, accepted and rejected), the same end state and dense output to
    rounding."""
    m = get_model(name)
    p = m.defaults(V=V)
    a = _args(m, p)
    x0 = np.array(m.linearise(p).x, dtype=float)
    x0[0] += 0.02
    t_eval = np.linspace(0.0, 0.2, 57)
    ref = scipy.integrate.solve_ivp(lambda _t, y: np.array(m.compiled.rhs_scalar(*y, *a, 0.0)),
                                    (0.0, 0.2), x0, method="DOP853", rtol=1e-9, atol=1e-11,
                                    max_step=2e-3, t_eval=t_eval)
    rows = np.arange(m.n_states, dtype=np.int64)
    samples = np.empty((m.n_states, t_eval.size))
    y, status, nfev = compiled.dop853(K.rhs_kernel(m.compiled), 0, m.n_states, 0, x0, 0.0, 0.2,
                                      np.array([*a, 0.0]), 1e-9, 1e-11, 2e-3, t_eval, rows,
                                      samples)
    assert status == compiled.REACHED
    assert nfev == ref.nfev
    scale = np.max(np.abs(ref.y), axis=1, keepdims=True) + 1e-12
    assert np.max(np.abs(samples - ref.y) / scale) < 1e-9
    np.testing.assert_allclose(y, ref.y[:, -1], rtol=1e-9, atol=1e-12 * scale.max())


@pytest.mark.parametrize("name,V", [("1dof", 60.0), ("dst7", 40.0), ("1dof-friction", 100.0)])
def test_compiled_shooting_equals_the_scipy_path(name, V):
    """φ(T), the monodromy matrix, ∂φ/∂p and ψ over the period: compiled vs scipy's DOP853 on
    the math path."""
    m = get_model(name)
    p = m.defaults(V=V)
    fast = Flow(m, p, "V")
    slow = Flow(m, p, "V")
    slow.kernels = None
    assert fast.kernels is not None
    x0 = np.array(m.linearise(p).x, dtype=float)
    x0[fast.yaw] += 0.03
    T = 0.02
    for variational in (True, False):
        got = fast.shoot(x0, T, V, variational, samples=129)
        ref = slow.shoot(x0, T, V, variational, samples=129)
        for g, r in zip(got, ref):
            if r is None:
                assert g is None
                continue
            scale = max(1.0, float(np.max(np.abs(r))))
            assert np.max(np.abs(np.asarray(g) - r)) < 1e-9 * scale


def test_a_motion_that_blows_up_is_not_converged(tmp_path):
    """y' = y² from 1 blows up at t = 1: the compiled path stops and says so (NoConvergence),
    never returns a number."""
    src = tmp_path / "blowup.toml"
    src.write_text("""
[model]
name = "blowup"
title = "y' = y^2 (a test)"
states = ["psi"]
[parameters]
V = { default = 1, unit = "m/s", description = "a parameter", min = 0 }
[equations]
psi = "psi**2 + V - 1"
""")
    m = load_model_file(src)
    flow = Flow(m, m.defaults(), "V")
    assert flow.kernels is not None
    with pytest.raises(NoConvergence, match="integration failed"):
        flow.shoot(np.array([1.0]), 2.0, 1.0, variational=False)


def test_a_kernel_file_that_differs_is_rewritten(cache):
    """The cache folder's kernel must be the text LaGeSh generates: a file changed on disk is
    written again before it is imported."""
    m = get_model("1dof")
    text = K._module_text(*_kernel_tree(m))
    K._load(text)
    (path,) = cache.glob("kernel_*.py")
    assert path.read_text() == text
    path.write_text(text.replace("_out[0] =", "_out[0] = 1e9 +"))
    K._load(text)
    assert path.read_text() == text


def test_no_cache_folder_still_compiles(monkeypatch, tmp_path):
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    monkeypatch.setenv("LAGESH_CACHE_DIR", str(blocked))
    assert K.cache_dir() is None
    m = get_model("1dof")
    kernel = K._load(K._module_text(*_kernel_tree(m)))
    a = _args(m, m.defaults())
    x = np.array([0.01, -0.02, 0.003])
    out = np.empty(3)
    kernel(x, np.array([*a, 0.0]), out)
    np.testing.assert_allclose(out, m.compiled.rhs_scalar(*x, *a, 0.0), rtol=1e-13)


def _kernel_tree(model):
    from lagesh.models.codegen import _DagPrinter, check_generated

    c = model.compiled
    printer = _DagPrinter({s: f"_a{k}" for k, s in enumerate(c._args())}, "math")
    source = printer.source([c.expressions[s] for s in c.states])
    return K._as_kernel(check_generated(source), len(c.states)), printer.namespace


def test_sign_kernel_function():
    from lagesh.models.kernel_support import sign

    assert [sign(-2.0), sign(0.0), sign(3.0)] == [-1.0, 0.0, 1.0]
    assert math.isnan(sign(math.nan))


def test_batched_windows_compiled_and_numpy_agree(monkeypatch):
    """The batched integrator's windows in compiled code and on numpy arrays: the same
    algorithm, so the same verdicts and amplitudes to well within the settle tolerance."""
    from lagesh.analysis.integration.batched import batched_limit_cycles
    from lagesh.analysis.integration.verdict import SettleRule

    m = get_model("1dof")
    p = m.defaults(Fz=19000.0).replace(e=np.array([[0.05], [0.2]]),
                                       V=np.array([[30.0, 90.0, 180.0]]))
    rule = SettleRule(t_max=6.0)
    fast = batched_limit_cycles(m, p, rule)
    monkeypatch.setenv("LAGESH_NO_KERNELS", "1")
    slow = batched_limit_cycles(m, p, rule)
    assert list(fast.status.ravel()) == list(slow.status.ravel())
    assert "limit cycle" in set(fast.status.ravel())
    np.testing.assert_allclose(fast.amplitude, slow.amplitude, rtol=1e-5, atol=1e-9)


def test_limit_cycle_compiled_and_scipy_agree(monkeypatch):
    from lagesh.analysis.dynamics.limit_cycle import limit_cycle

    m = get_model("1dof-friction")
    p = m.defaults(e=0.1325, Fz=10000.0, M_f=5.0, V=100.0)
    fast = limit_cycle(m, p)
    monkeypatch.setenv("LAGESH_NO_KERNELS", "1")
    slow = limit_cycle(m, p)
    assert fast.status == slow.status == "limit cycle"
    assert abs(fast.amplitude - slow.amplitude) < 1e-6 * slow.amplitude
    assert fast.t_run == slow.t_run


def test_tracked_cycles_compiled_against_scipy_shooting(monkeypatch):
    """The tracking map's Newton by the exact variational equations (compiled): the periods of
    the continuation's shooting on scipy's DOP853 (an independent path) to 1e-8 (the map shoots at
    rtol 1e-9); the fixed-step
    difference shooter (models without kernels) within its 64-steps-a-period accuracy."""
    from lagesh.analysis.dynamics.amplitude_shooting import STEPS_PER_PERIOD, CycleShooter
    from lagesh.analysis.dynamics.branch import BranchFollower, ContinuationSettings
    from lagesh.analysis.dynamics.limit_cycle import limit_cycle
    from lagesh.analysis.integration.settings import BATCHED
    from lagesh.analysis.integration.verdict import SettleRule

    m = get_model("1dof")
    rule = SettleRule()
    speeds = np.array([60.0, 120.0])
    guesses, periods = [], []
    for V in speeds:  # a settled run's last state and period: the guesses
        p = m.defaults(Fz=19000.0, e=0.1, V=float(V))
        run = limit_cycle(m, p, rule)
        assert run.status == "limit cycle"
        guesses.append(_state_at_end(m, p, run))
        periods.append(1.0 / run.frequency_hz)
    x0, T = np.array(guesses).T, np.array(periods)
    args = [speeds if nm == "V" else float(v) for nm, v in
            m.defaults(Fz=19000.0, e=0.1).as_dict(list(m.parameter_names)).items()]
    fast = CycleShooter(m, rule, BATCHED, STEPS_PER_PERIOD)
    assert fast.kernels is not None
    got = fast.correct(x0, T, x0, args)
    slow = CycleShooter(m, rule, BATCHED, STEPS_PER_PERIOD)
    slow.kernels = None
    fixed = slow.correct(x0, T, x0, args)
    monkeypatch.setenv("LAGESH_NO_KERNELS", "1")
    ref = []
    for k, V in enumerate(speeds):
        p = m.defaults(Fz=19000.0, e=0.1, V=float(V))
        follower = BranchFollower(m, p, "V", 1.0, 200.0, ContinuationSettings())
        assert follower.flow.kernels is None
        ref.append(follower.correct_at(x0[:, k], T[k], float(V)).T)
    assert got[2].all() and fixed[2].all()
    np.testing.assert_allclose(got[1], ref, rtol=1e-8)
    np.testing.assert_allclose(fixed[1], ref, rtol=1e-4)


def _state_at_end(model, params, run):
    """The state at the end of a settled run (its last window integrated again)."""
    from lagesh.analysis.integration import TIME_HISTORY, integrate

    f = model.scalar_rhs(params)
    x = np.array(model.linearise(params).x, dtype=float)
    x[Flow(model, params, "V").yaw] += run.rule.psi0
    sol = integrate(f, (0.0, run.t_run), x, TIME_HISTORY)
    return sol.y[:, -1]


def test_the_cache_folder_is_bounded(cache, monkeypatch):
    monkeypatch.setattr(K, "MAX_CACHED_KERNELS", 8)
    cache.mkdir(parents=True)
    for k in range(8):
        (cache / f"kernel_{k:032d}.py").write_text("# old\n")
    m = get_model("1dof")
    K._load(K._module_text(*_kernel_tree(m)))
    assert len(list(cache.glob("kernel_*.py"))) == 8 - 2 + 1


def test_a_kernel_numba_cannot_compile_leaves_the_numpy_path(monkeypatch):
    """Where numba refuses a model's kernel, there is none (None) and shooting takes scipy's
    path — the same numbers — instead of failing."""
    from numba.core.errors import TypingError

    src = Path(__file__).parent / "model_files" / "hopf_normal_form.toml"
    m = load_model_file(src)

    def refuse(_text):
        raise TypingError("a construct numba does not type")

    monkeypatch.setattr(K, "_load", refuse)
    cache = m.compiled._parameter_columns
    try:
        assert K.rhs_kernel(m.compiled) is None
        name = m.parameter_names[0]
        flow = Flow(m, m.defaults(), name)
        assert flow.kernels is None
        x0 = np.array(m.linearise(m.defaults()).x, dtype=float) + 0.1
        x, M, _, _ = flow.shoot(x0, 0.5, float(m.defaults().as_dict([name])[name]), True)
        assert np.all(np.isfinite(x)) and np.all(np.isfinite(M))
    finally:  # the model may be shared with other tests: forget the refused kernels
        for key in [k for k in cache if isinstance(k, tuple) and k[:1] == ("kernel",)]:
            del cache[key]


@pytest.mark.parametrize("t1", [-0.01, math.nan, math.inf])
def test_a_span_that_is_not_forward_and_finite_is_refused(t1):
    m = get_model("1dof")
    a = _args(m, m.defaults())
    x0 = np.array([0.01, 0.0, 0.0])
    _y, status, _ = compiled.dop853(K.rhs_kernel(m.compiled), 0, 3, 0, x0, 0.0, t1,
                                   np.array([*a, 0.0]), 1e-9, 1e-11, math.inf, np.empty(0),
                                   np.zeros(0, dtype=np.int64), np.empty((0, 0)))
    assert status == compiled.BAD_SPAN
    flow = Flow(m, m.defaults(), "V")
    with pytest.raises(NoConvergence, match="not a finite time"):
        flow.shoot(x0, t1, 100.0, variational=True)


@pytest.mark.parametrize("change", [
    ("import math\n", "import math\nimport os\n"),
    ("_f_sin = math.sin", "_f_sin = __import__"),
    ("_out[0] =", "_out[0] = open('x') or"),
    ("_a0 = _y[0]", "_a0 = _y[1]"),
    ("@numba.njit(SIGNATURE, cache=True)", "@numba.njit(SIGNATURE, cache=True, boundscheck=False)"),
    ("def _kernel(_y, _p, _out):", "def _kernel(_y, _p, _out, x=print):"),
])
def test_a_kernel_module_other_than_lagesh_writes_is_refused(change):
    from lagesh.models.modelfile import ModelFileError

    text = K._module_text(*_kernel_tree(get_model("1dof")))
    K.check_kernel_module(text)  # what LaGeSh writes passes
    old, new = change
    assert old in text
    with pytest.raises(ModelFileError, match="never writes"):
        K.check_kernel_module(text.replace(old, new, 1))


def test_batched_windows_on_threads_equal_one_thread():
    """A compiled window's points shared by threads: every point's result the same bit for bit
    (each point's steps are its own)."""
    from lagesh.analysis.dynamics.batched_parallel import parallel_limit_cycles
    from lagesh.analysis.integration.verdict import SettleRule

    m = get_model("1dof")
    p = m.defaults(Fz=19000.0).replace(e=np.linspace(0.02, 0.28, 7)[:, None],
                                       V=np.linspace(20.0, 190.0, 9)[None, :])
    rule = SettleRule(t_max=4.0)
    one = parallel_limit_cycles(m, p, rule, workers=1, threads=1)
    two = parallel_limit_cycles(m, p, rule, workers=1, threads=2)
    assert {"limit cycle", "decayed"} <= set(one.status.ravel())
    np.testing.assert_array_equal(one.status, two.status)
    np.testing.assert_array_equal(one.amplitude, two.amplitude)
    np.testing.assert_array_equal(one.steps, two.steps)


def test_the_search_is_the_same_on_any_number_of_threads(monkeypatch):
    from lagesh.analysis.dynamics import seeds
    from lagesh.analysis.progress import run

    m = get_model("1dof-friction")
    p = m.defaults(e=0.1325, Fz=10000.0, M_f=20.0)
    search = seeds.SeedSearch(values=6, t_max=3.0)
    got = []
    for threads in (1, 3):
        monkeypatch.setattr(seeds, "SEARCH_THREADS", threads)
        got.append(run(seeds.iter_seeds(m, p, "V", 40.0, 180.0, search)))
    # and the runs from an amplitude map's cycles
    from lagesh.analysis.dynamics.map_seeds import MapLine, iter_map_seeds

    line = MapLine("V", "M_f", 20.0, 20.0, 0.2, (90.0, 110.0), (0.11, 0.1), 2, "simulate")
    maps = []
    for threads in (1, 3):
        monkeypatch.setattr(seeds, "SEARCH_THREADS", threads)
        maps.append(run(iter_map_seeds(m, p, line, search)))
    assert maps[0].verdicts == maps[1].verdicts and maps[0].seeds
    for a, b in zip(maps[0].seeds, maps[1].seeds):
        np.testing.assert_array_equal(a.x0, b.x0)
    one, three = got
    assert one.verdicts == three.verdicts and one.seeds
    for a, b in zip(one.seeds, three.seeds):
        assert (a.value, a.psi0, a.amplitude, a.period) == (b.value, b.psi0, b.amplitude, b.period)
        np.testing.assert_array_equal(a.x0, b.x0)


def test_in_threads_runs_inline_on_its_own_threads_and_waits_for_every_slice():
    """A slice that asks for threads of its own runs them inline (no wait on itself); a slice
    that fails is raised only after the others have ended."""
    import threading
    import time

    from lagesh.analysis.integration.compiled import in_threads

    seen = np.zeros(12, dtype=int)

    def inner(lo, hi):
        seen[lo:hi] += 1

    def outer(lo, hi):
        in_threads(lambda a, b: inner(lo + a, lo + b), hi - lo, 2)

    done = threading.Event()
    t = threading.Thread(target=lambda: (in_threads(outer, 12, 2), done.set()))
    t.start()
    t.join(timeout=30)
    assert done.is_set(), "nested in_threads did not return"
    assert np.all(seen == 1)
    ended = []

    def flaky(lo, hi):
        if lo == 0:
            raise RuntimeError("slice 0")
        time.sleep(0.05)
        ended.append(lo)

    with pytest.raises(RuntimeError, match="slice 0"):
        in_threads(flaky, 8, 2)
    assert len(ended) == 7  # 8 slices of one point: every other slice had ended
