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
its returned list stored into ``out``. The module holding it is printed
(``ast.unparse``), checked again as a whole (:func:`check_kernel_module`: its
imports, bindings and one function of that form, the function's body by the
same whitelist) and that checked tree is what is compiled. The text is also
kept under :func:`cache_dir`, named by its hash (written again if the file
differs), and the module compiled under that file's name, so that numba keeps
the machine code beside it and a later run loads it instead of compiling: the
file itself is never run. No text of a model file reaches any of it.

Kernels exist only where numba does and the printer prints every node of the
model (else :func:`rhs_kernel`/:func:`flow_kernel` return None and callers
use the numpy/math path: the same integrator step for step, the same results
to rounding). Models above :data:`MAX_KERNEL_NODES` nodes are not compiled
(LLVM's time grows faster than the model; the math path is used).
"""

from __future__ import annotations

import ast
import hashlib
import math
import os
import sys
import types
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


#: The imports of every kernel module (and only these: :func:`check_kernel_module`).
_IMPORTS = ("import math\nimport numba\n"
            "from lagesh.models.kernel_support import SIGNATURE, sign\n")


def _module_text(tree: ast.Module, namespace: dict[str, Any]) -> str:
    """The kernel as a module: the printer's functions bound by name (only those used),
    then the rewritten, checked function, compiled by numba with :data:`SIGNATURE`."""
    used = sorted({node.id for node in ast.walk(tree)
                   if isinstance(node, ast.Name) and node.id.startswith("_f_")})
    lines = [_HEADER, _IMPORTS]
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
    """The kernel of module ``text``, compiled from its checked syntax tree
    (:func:`check_kernel_module`) — never from a file's text. With a cache folder the text is
    also kept there (written again if the file differs), and the module is compiled under that
    file's name, so numba keeps its machine code beside it and a later run loads that instead
    of compiling; without one, the kernel is compiled in memory, each time."""
    tree = check_kernel_module(text)
    digest = hashlib.sha256(text.encode()).hexdigest()[:32]
    name = f"lagesh_kernel_{digest}"
    folder = cache_dir()
    path = None if folder is None else folder / f"kernel_{digest}.py"
    if path is not None:
        try:
            current = path.read_text(encoding="utf-8") if path.exists() else None
            if current != text:  # new, or not what LaGeSh writes: (re)written atomically
                if current is None:
                    _prune(folder)  # type: ignore[arg-type]
                tmp = path.with_suffix(f".{os.getpid()}.tmp")
                tmp.write_text(text, encoding="utf-8")
                os.replace(tmp, path)
        except OSError:
            path = None
    module = sys.modules.get(name)
    if module is not None:  # compiled already in this process
        return _wrapped(module._kernel)
    if path is None:  # no cache: numba compiles it here, each time
        tree = check_kernel_module(text.replace("cache=True", "cache=False"))
    module = types.ModuleType(name)
    module.__file__ = str(path) if path is not None else "<lagesh kernel>"
    sys.modules[name] = module  # numba's cache finds the module by its name
    # The checked tree itself is compiled: only the syntax check_kernel_module allows.
    exec(compile(tree, module.__file__, "exec"), module.__dict__)  # noqa: S102 — checked
    return _wrapped(module._kernel)


def check_kernel_module(text: str) -> ast.Module:
    """Refuse a kernel module unless its syntax tree is exactly what :func:`_module_text`
    writes: the three fixed imports, bindings ``_f_<name> = math.<name> | abs | sign``, and one
    function ``_kernel(_y, _p, _out)`` decorated ``numba.njit(SIGNATURE, cache=…)`` whose body
    reads its arguments ``_a<k> = _y[k]`` / ``_p[k − n]`` in order, then holds what
    :func:`~lagesh.models.codegen.check_generated` allows (rebuilt as that function and
    checked by it), then stores ``_out[i] = …`` in order. Returns the checked tree; raises
    :class:`~lagesh.models.modelfile.ModelFileError` otherwise."""
    from lagesh.models.modelfile import ModelFileError

    def refuse(what: str) -> ModelFileError:
        return ModelFileError(f"a kernel module holds {what}, which LaGeSh never writes; refused")

    tree = ast.parse(text, mode="exec")
    body = list(tree.body)
    head = [ast.dump(st) for st in ast.parse(_IMPORTS).body]
    if [ast.dump(st) for st in body[:len(head)]] != head:
        raise refuse("imports other than its three")
    body = body[len(head):]
    while body and isinstance(body[0], ast.Assign):
        st = body.pop(0)
        ok = (len(st.targets) == 1 and isinstance(st.targets[0], ast.Name)
              and st.targets[0].id.startswith("_f_")
              and (isinstance(st.value, ast.Name) and st.value.id in ("abs", "sign")
                   or isinstance(st.value, ast.Attribute) and isinstance(st.value.value, ast.Name)
                   and st.value.value.id == "math" and st.value.attr.isidentifier()))
        if not ok:
            raise refuse("a binding other than of a printed function")
    if len(body) != 1 or not isinstance(body[0], ast.FunctionDef):
        raise refuse("something besides one kernel function")
    fn = body[0]
    deco = [ast.dump(d) for d in fn.decorator_list]
    allowed = [ast.dump(ast.parse(f"numba.njit(SIGNATURE, cache={c})", mode="eval").body)
               for c in (True, False)]
    if fn.name != "_kernel" or len(deco) != 1 or deco[0] not in allowed \
            or [a.arg for a in fn.args.args] != ["_y", "_p", "_out"] or fn.args.vararg \
            or fn.args.kwarg or fn.args.kwonlyargs or fn.args.defaults or fn.returns:
        raise refuse("a kernel function of another form")

    def item(node: ast.AST, array: str) -> int | None:
        if (isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name)
                and node.value.id == array and isinstance(node.slice, ast.Constant)
                and type(node.slice.value) is int):
            return int(node.slice.value)
        return None

    stmts = list(fn.body)
    args: list[str] = []
    n_states = 0
    while stmts and isinstance(stmts[0], ast.Assign) and len(stmts[0].targets) == 1 \
            and isinstance(stmts[0].targets[0], ast.Name) \
            and stmts[0].targets[0].id == f"_a{len(args)}":
        k = len(args)
        y, p = item(stmts[0].value, "_y"), item(stmts[0].value, "_p")
        if y == k and n_states == k:
            n_states += 1
        elif p != k - n_states:
            raise refuse("an argument read out of order")
        args.append(stmts.pop(0).targets[0].id)  # type: ignore[union-attr]
    stores = []
    while stmts and isinstance(stmts[-1], ast.Assign) and len(stmts[-1].targets) == 1 \
            and item(stmts[-1].targets[0], "_out") is not None:
        stores.insert(0, stmts.pop())
    if [item(st.targets[0], "_out") for st in stores] != list(range(len(stores))):  # type: ignore[attr-defined]
        raise refuse("results stored out of order")
    generated = ast.Module(body=[ast.FunctionDef(
        name="_generated",
        args=ast.arguments(posonlyargs=[], args=[ast.arg(arg=a) for a in args], vararg=None,
                           kwonlyargs=[], kw_defaults=[], kwarg=None, defaults=[]),
        body=[*stmts, ast.Return(value=ast.List(elts=[st.value for st in stores],  # type: ignore[attr-defined]
                                                ctx=ast.Load()))],
        decorator_list=[], returns=None,
        **({"type_params": []} if sys.version_info >= (3, 12) else {}))], type_ignores=[])
    check_generated(ast.unparse(ast.fix_missing_locations(generated)))
    return tree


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
