"""A model's equations compiled to machine code by numba: kernels for the compiled integrator.

A *kernel* is ``kernel(y, p, out)`` on float64 arrays: ``y`` holds the states
(it may be longer: only its first n entries are read), ``p`` the parameters in
the model's order and then the input, and ``out`` receives the expressions —
f (:func:`rhs_kernel`), or f, ∂f/∂x row by row and ∂f/∂p for each named
parameter (:func:`flow_kernel`, the layout of
:meth:`~lagesh.models.symbolic.CompiledModel.flow_parts`). Every kernel has
the one signature :data:`~lagesh.models.kernel_support.SIGNATURE`, so the integrator
(:mod:`lagesh.analysis.integration.compiled`), compiled once for that
signature and cached on disk, takes any model's kernel without being compiled
again.

The source is the DAG printer's (:mod:`lagesh.models.codegen`), checked by
its whitelist (:func:`~lagesh.models.codegen.check_generated`); that checked
syntax tree is then rewritten here — its arguments read from ``y`` and ``p``,
its returned list stored into ``out`` — and printed back (``ast.unparse``)
into a small module under :func:`cache_dir`, named by the hash of its text,
where numba keeps the machine code beside it (a later run loads it instead of
compiling again). Before a kernel file is imported it must be exactly the text
generated now (else it is rewritten): no text of a model file reaches it, and
no edited file is run.

Kernels exist only where numba does and the printer prints every node of the
model (else :func:`rhs_kernel`/:func:`flow_kernel` return None and callers
use the numpy/math path: the same integrator step for step, the same results
to rounding). Models above :data:`MAX_KERNEL_NODES` nodes are not compiled
(LLVM's time grows faster than the model; the math path is used).
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import math
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import sympy as sp

from lagesh.models.codegen import _DagPrinter, _Unsupported, check_generated
from lagesh.models.expression_dag import ExpressionDag

if TYPE_CHECKING:
    from lagesh.models.symbolic import CompiledModel

#: Largest expression DAG (nodes) compiled to a kernel.
MAX_KERNEL_NODES = 20_000

Kernel = Callable[..., None]


def numba_available() -> bool:
    """Whether numba imports (it is a dependency; a broken install falls back to the math
    path rather than failing)."""
    try:
        import numba  # noqa: F401
    except ImportError:  # pragma: no cover — depends on the installation
        return False
    return True


def kernel_signature() -> Any:
    """``void(float64[::1] y, float64[::1] p, float64[::1] out)`` (numba's type)."""
    from lagesh.models.kernel_support import SIGNATURE

    return SIGNATURE


def rhs_kernel(compiled: CompiledModel) -> Kernel | None:
    """f as a kernel (None where none can be compiled, or with ``LAGESH_NO_KERNELS=1`` set:
    the callers then take the numpy/math path)."""
    key = ("kernel", "rhs", bool(os.environ.get("LAGESH_NO_KERNELS")))
    cache = compiled._parameter_columns
    if key not in cache:
        cache[key] = _compile(compiled, [compiled.expressions[s] for s in compiled.states])
    return cache[key]  # type: ignore[no-any-return]


def flow_kernel(compiled: CompiledModel, names: Sequence[str]) -> Kernel | None:
    """f, ∂f/∂x (row by row) and ∂f/∂p for each of ``names`` as one kernel (None where none
    can be compiled)."""
    key = ("kernel", "flow", bool(os.environ.get("LAGESH_NO_KERNELS")), *names)
    cache = compiled._parameter_columns
    if key not in cache:
        F = [compiled.expressions[s] for s in compiled.states]
        cols = compiled._columns(tuple(names))
        exprs = [*F, *compiled._jacobian_entries(), *(e for c in cols for e in c)]
        cache[key] = _compile(compiled, exprs)
    return cache[key]  # type: ignore[no-any-return]


def _compile(compiled: CompiledModel, exprs: list[sp.Expr]) -> Kernel | None:
    if os.environ.get("LAGESH_NO_KERNELS") or not numba_available():
        return None
    dag = ExpressionDag([])
    if sum(dag.size(e) for e in exprs) > MAX_KERNEL_NODES:
        return None
    args = compiled._args()
    names = {a: f"_a{k}" for k, a in enumerate(args)}
    printer = _DagPrinter(names, "math")
    try:
        source = printer.source(exprs)
    except _Unsupported:
        return None
    tree = _as_kernel(check_generated(source), len(compiled.states))
    text = _module_text(tree, printer.namespace)
    from numba.core.errors import NumbaError

    try:
        return _load(text)
    except (NumbaError, TypeError, ValueError, OverflowError, RecursionError, MemoryError):
        # numba could not compile it (a construct it does not type): the numpy/math path
        # computes the same thing, so the analysis goes on without the kernel.
        return None


#: The first line of every kernel file: what it is and where it comes from.
_HEADER = ("# A LaGeSh kernel, generated from a model's checked expressions by "
           "lagesh.models.kernels: do not edit (it is rewritten if it differs).\n")


def _module_text(tree: ast.Module, namespace: dict[str, Any]) -> str:
    """The kernel as a module: the printer's functions bound by name (only those used),
    then the rewritten, checked function, compiled by numba with :data:`SIGNATURE`."""
    used = sorted({node.id for node in ast.walk(tree)
                   if isinstance(node, ast.Name) and node.id.startswith("_f_")})
    lines = [_HEADER, "import math\n", "import numba\n",
             "from lagesh.models.kernel_support import SIGNATURE, sign\n"]
    for nm in used:
        lines.append(f"{nm} = {_binding(nm, namespace.get(nm))}\n")
    lines.append("\n\n@numba.njit(SIGNATURE, cache=True)\n")
    lines.append(ast.unparse(tree) + "\n")
    return "".join(lines)


def _binding(name: str, value: Any) -> str:
    """How a kernel module binds the printer's function ``name`` (math's function of that
    name, the builtin abs, nan, or the compiled sign)."""
    if name == "_f_sign":
        return "sign"
    if name == "_f_nan":
        return "math.nan"
    if value is abs:
        return "abs"
    fn = getattr(value, "__name__", None)
    if fn is not None and getattr(math, fn, None) is value:
        return f"math.{fn}"
    raise _Unsupported(name)  # pragma: no cover — every math-mode function is one of these


def cache_dir() -> Path | None:
    """Where kernels and their machine code are kept: ``$LAGESH_CACHE_DIR``, else
    ``$XDG_CACHE_HOME/lagesh``, else ``~/.cache/lagesh`` (its ``kernels`` folder); None if
    it cannot be made (kernels are then compiled in memory, each time)."""
    root = os.environ.get("LAGESH_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"),
        "lagesh")
    folder = Path(root) / "kernels"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return folder if os.access(folder, os.W_OK) else None


#: Most kernel files kept in the cache folder: beyond it the least recently used quarter is
#: removed (with numba's machine code for them) before a new one is written.
MAX_CACHED_KERNELS = 400


def _prune(folder: Path) -> None:
    files = sorted(folder.glob("kernel_*.py"), key=lambda f: f.stat().st_atime)
    if len(files) < MAX_CACHED_KERNELS:
        return
    for old in files[:len(files) // 4]:
        for f in (old, *(folder / "__pycache__").glob(f"{old.stem}.*")):
            try:
                f.unlink()
            except OSError:
                pass  # another process's; it goes next time


def _load(text: str) -> Kernel | None:
    """The kernel of module ``text``, from the cache folder (its machine code cached by
    numba beside it) or, where there is none, compiled in memory."""
    digest = hashlib.sha256(text.encode()).hexdigest()[:32]
    folder = cache_dir()
    namespace: dict[str, Any]
    if folder is None:
        namespace = {}
        exec(compile(text.replace("cache=True", "cache=False"), "<lagesh kernel>", "exec"),  # noqa: S102
             namespace)
        return _wrapped(namespace["_kernel"])
    path = folder / f"kernel_{digest}.py"
    try:
        current = path.read_text(encoding="utf-8") if path.exists() else None
        if current != text:  # new, or not what LaGeSh writes: (re)written atomically
            if current is None:
                _prune(folder)
            tmp = path.with_suffix(f".{os.getpid()}.tmp")
            tmp.write_text(text, encoding="utf-8")
            os.replace(tmp, path)
    except OSError:
        namespace = {}
        exec(compile(text.replace("cache=True", "cache=False"), "<lagesh kernel>", "exec"),  # noqa: S102
             namespace)
        return _wrapped(namespace["_kernel"])
    spec = importlib.util.spec_from_file_location(f"lagesh_kernel_{digest}", path)
    assert spec is not None and spec.loader is not None
    module = sys.modules.get(spec.name)
    if module is None:
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module  # numba's cache finds the module by its name
        spec.loader.exec_module(module)  # the text just checked to be the one generated above
    return _wrapped(module._kernel)


def _wrapped(dispatcher: Any) -> Kernel:
    from lagesh.models.kernel_support import Kernel as Compiled

    return Compiled(dispatcher)


def _as_kernel(tree: ast.Module, n_states: int) -> ast.Module:
    """The checked ``_generated(_a0, …)`` rewritten as ``_kernel(_y, _p, _out)``: each
    argument read from ``_y`` (the states) or ``_p`` (the rest), each returned value stored
    into ``_out``. Only nodes built here are added."""
    fn = tree.body[0]
    assert isinstance(fn, ast.FunctionDef)
    returned = fn.body[-1]
    assert isinstance(returned, ast.Return) and isinstance(returned.value, (ast.List, ast.Tuple))

    def item(array: str, index: int, ctx: ast.expr_context) -> ast.Subscript:
        return ast.Subscript(value=ast.Name(id=array, ctx=ast.Load()),
                             slice=ast.Constant(value=index), ctx=ctx)

    reads: list[ast.stmt] = []
    for k, a in enumerate(fn.args.args):
        source = item("_y", k, ast.Load()) if k < n_states else item("_p", k - n_states, ast.Load())
        reads.append(ast.Assign(targets=[ast.Name(id=a.arg, ctx=ast.Store())], value=source))
    stores: list[ast.stmt] = [ast.Assign(targets=[item("_out", i, ast.Store())], value=v)
                              for i, v in enumerate(returned.value.elts)]
    kernel = ast.FunctionDef(
        name="_kernel",
        args=ast.arguments(posonlyargs=[], args=[ast.arg(arg=nm) for nm in ("_y", "_p", "_out")],
                           vararg=None, kwonlyargs=[], kw_defaults=[], kwarg=None, defaults=[]),
        body=[*reads, *fn.body[:-1], *stores], decorator_list=[], returns=None,
        **({"type_params": []} if sys.version_info >= (3, 12) else {}))
    return ast.fix_missing_locations(ast.Module(body=[kernel], type_ignores=[]))
