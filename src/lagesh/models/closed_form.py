"""The thesis models' linearisation in closed form: the fast path of their files.

The bundled ``1dof`` and ``2dof`` model files (``files/1dof.toml``,
``files/2dof.toml``) are the models: their states, parameters and nonlinear
equations. Their Jacobian at the origin (their equilibrium for every
parameter value) is the thesis's matrix A, written out here by hand; a
:class:`ClosedForm` (:data:`ONE_DOF`, :data:`TWO_DOF`) is attached to the
bundled file's model as its strategy for equilibria, state matrices and
characteristic polynomials (:class:`~lagesh.models.linearisation.LinearisationPath`).
Every builder broadcasts: any parameter may be an array, and the result has
that broadcast shape in front of the matrix axes. The characteristic
polynomial det(sI − A) is computed in closed form from the parameters (no
matrix is built), which is what makes million-point maps cheap. Tests hold
the closed forms to the files' exact Jacobians, characteristic polynomials
and equilibria.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lagesh.models.linearisation import Equilibrium, Linearisation
from lagesh.models.parameters import GearParameters

Array = NDArray[np.float64]


@dataclass(frozen=True)
class MatrixEntries:
    """The non-trivial entries of A, named by row and column (``aRC``).

    1-DOF uses a10, a11, a1y (the ψ'' row) and V, e−a, ayy (the y1 row);
    2-DOF adds the δ'' row (a30, a32, a33, a3y) and lg in the y1 row.
    """

    a10: Array | float
    a11: Array | float
    a1y: Array | float
    a30: Array | float
    a32: Array | float
    a33: Array | float
    a3y: Array | float
    ay0: Array | float
    ay1: Array | float
    ay3: Array | float
    ayy: Array | float


def matrix_entries(p: GearParameters, lateral: bool = True) -> MatrixEntries:
    """Entries of A (the thesis's linearised model); ``lateral=False``: the 1-DOF model's only (the δ rows,
    whose parameters a 1-DOF set does not hold, are 0)."""
    if lateral:
        a30, a32, a33 = p.Fz * p.e / p.Ix, -p.k_delta / p.Ix, -p.c_delta / p.Ix
        a3y, ay3 = -p.lg * p.Fz * p.C_f_alpha / (p.Ix * p.sigma), p.lg
    else:
        a30 = a32 = a33 = a3y = ay3 = 0.0
    return MatrixEntries(
        a10=-p.k_psi / p.Iz,
        a11=-p.c_psi / p.Iz + p.K / (p.V * p.Iz),
        a1y=p.Fz * (p.C_m_alpha - p.e * p.C_f_alpha) / (p.Iz * p.sigma),
        a30=a30,
        a32=a32,
        a33=a33,
        a3y=a3y,
        ay0=p.V,
        ay1=p.e - p.a,
        ay3=ay3,
        ayy=-p.V / p.sigma,
    )


def _fill(shape: tuple[int, ...], n: int, entries: dict[tuple[int, int], object]) -> Array:
    A = np.zeros(shape + (n, n))
    for (i, j), v in entries.items():
        A[..., i, j] = v
    return A


def _input(n: int, p: GearParameters) -> Array:
    B = np.zeros(p.shape + (n, 1))
    B[..., 1, 0] = 1.0 / np.asarray(p.Iz)
    return B


def one_dof_matrices(p: GearParameters) -> tuple[Array, Array]:
    """A (…, 3, 3) and B (…, 3, 1) of the 1-DOF model, state [ψ, ψ', y1]."""
    m = matrix_entries(p, lateral=False)
    shape = p.shape
    A = _fill(
        shape,
        3,
        {(0, 1): 1.0, (1, 0): m.a10, (1, 1): m.a11, (1, 2): m.a1y,
         (2, 0): m.ay0, (2, 1): m.ay1, (2, 2): m.ayy},
    )
    return A, _input(3, p)


def two_dof_matrices(p: GearParameters) -> tuple[Array, Array]:
    """A (…, 5, 5) and B (…, 5, 1) of the 2-DOF model, state [ψ, ψ', δ, δ', y1]."""
    m = matrix_entries(p)
    shape = p.shape
    A = _fill(
        shape,
        5,
        {(0, 1): 1.0, (1, 0): m.a10, (1, 1): m.a11, (1, 4): m.a1y,
         (2, 3): 1.0, (3, 0): m.a30, (3, 2): m.a32, (3, 3): m.a33, (3, 4): m.a3y,
         (4, 0): m.ay0, (4, 1): m.ay1, (4, 3): m.ay3, (4, 4): m.ayy},
    )
    return A, _input(5, p)


# --- characteristic polynomial in closed form --------------------------------
# Polynomials are lists of broadcastable coefficient arrays, highest power first.
Poly = list


def _pmul(p: Sequence[object], q: Sequence[object]) -> Poly:
    out: list[object] = [0.0] * (len(p) + len(q) - 1)
    for i, a in enumerate(p):
        for j, b in enumerate(q):
            out[i + j] = out[i + j] + a * b  # type: ignore[operator]
    return out


def _padd(*polys: Sequence[object]) -> Poly:
    n = max(len(p) for p in polys)
    out: list[object] = [0.0] * n
    for p in polys:
        for k, c in enumerate(p):
            idx = n - len(p) + k
            out[idx] = out[idx] + c  # type: ignore[operator]
    return out


def _pscale(p: Sequence[object], c: object) -> Poly:
    return [c * a for a in p]  # type: ignore[operator]


def characteristic_columns(p: GearParameters, lateral: bool = True) -> list[Array | float]:
    """The coefficients of det(sI − A), highest power first, one array per power.

    Not broadcast to a common shape: a coefficient that depends on one grid
    axis only keeps that axis' shape. Writing the yaw equation as
    P(s)Ψ = a1y·Y with P = s² − a11·s − a10, the lateral one as
    D(s)Δ = a30·Ψ + a3y·Y with D = s² − a33·s − a32, and the tyre as
    (s − ayy)Y = (V + (e−a)s)Ψ + lg·sΔ:

    * 1-DOF (``lateral=False``): det = P·(s − ayy) − a1y·(V + (e−a)s)
    * 2-DOF: det = P·D·(s − ayy) − a3y·lg·s·P − a1y·(a30·lg·s + D·(V + (e−a)s))
    """
    m = matrix_entries(p, lateral)
    P = [1.0, -m.a11, -m.a10]
    tyre = [1.0, -m.ayy]
    drive = [m.ay1, m.ay0]  # (e − a)s + V
    if not lateral:
        poly = _padd(_pmul(P, tyre), _pscale(drive, -m.a1y))
    else:
        D = [1.0, -m.a33, -m.a32]
        poly = _padd(
            _pmul(_pmul(P, D), tyre),
            _pscale(_pmul(P, [m.ay3, 0.0]), -m.a3y),
            _pscale(_padd([m.a30 * m.ay3, 0.0], _pmul(D, drive)), -m.a1y),
        )
    return poly  # type: ignore[return-value]


@dataclass(frozen=True)
class ClosedForm:
    """A thesis model's linearisation in closed form (see the module doc): the strategy
    its :class:`~lagesh.models.model.GearModel` delegates to, for the bundled file whose
    states and parameters these are. Its equilibrium is the origin everywhere."""

    name: str  #: the bundled model it belongs to
    states: tuple[str, ...]
    parameters: tuple[str, ...]  #: the parameters its formulas read
    lateral: bool  #: the 2-DOF model's δ rows
    matrices: Callable[[GearParameters], tuple[Array, Array]]
    coordinate_pairs: tuple[tuple[str, str], ...]  #: coordinate → its rate state

    def __reduce__(self) -> tuple[Any, ...]:
        return (by_name, (self.name,))

    @property
    def coordinates(self) -> dict[str, str]:
        return dict(self.coordinate_pairs)

    def state_matrices(self, params: GearParameters) -> tuple[Array, Array]:
        return self.matrices(params)

    def characteristic_columns(self, params: GearParameters) -> list[Any]:
        return characteristic_columns(params, self.lateral)

    def equilibrium(self, params: GearParameters) -> Equilibrium:
        shape = params.shape
        return Equilibrium(np.zeros(shape + (len(self.states),)), np.ones(shape, dtype=bool), 0)

    def linearise(self, params: GearParameters) -> Linearisation:
        A, b = self.matrices(params)
        n = len(self.states)
        eq = self.equilibrium(params)
        return Linearisation(params.shape, eq.x, eq.found, 0,
                             [A[..., i, j] for i in range(n) for j in range(n)],
                             [b[..., i, 0] for i in range(n)])


_YAW = ("k_psi", "c_psi", "Iz", "K", "Fz", "C_m_alpha", "C_f_alpha", "a", "e", "V", "sigma")
ONE_DOF = ClosedForm("1dof", ("psi", "dpsi", "y1"), _YAW, False, one_dof_matrices,
                     (("psi", "dpsi"),))
TWO_DOF = ClosedForm("2dof", ("psi", "dpsi", "delta", "ddelta", "y1"),
                     _YAW + ("k_delta", "c_delta", "Ix", "lg"), True, two_dof_matrices,
                     (("psi", "dpsi"), ("delta", "ddelta")))
#: The closed forms there are, by the name of the bundled model each belongs to.
CLOSED_FORMS = {c.name: c for c in (ONE_DOF, TWO_DOF)}


def by_name(name: str) -> ClosedForm:
    """The closed form of bundled model ``name`` (how one is unpickled)."""
    return CLOSED_FORMS[name]
