"""What the data determine: covariance, identifiability by the SVD, the combinations named.

The weighted Jacobian J (residuals divided by their σ) by the unknowns
(scaled parameters u, then the records' initial states) gives the
covariance (JᵀJ)⁻¹ — σ² is in the weights. The initial states are nuisance
parameters: their columns are projected out of the parameters' (the Schur
complement), so the parameters' covariance is the marginal one.

**Identifiability.** The projected sensitivities are scaled to relative
changes of each parameter (by max(|θ̂|, 10⁻³·(hi − lo))) and decomposed,
J_rel = U S Vᵀ. A singular value sₖ is *weak* when

* sₖ < :data:`REL_THRESHOLD` · s_max (structurally: the data cannot tell the
  direction apart at all, whatever the noise), or
* t₀.₉₇₅ / sₖ > :data:`MAX_RELATIVE_CI` (practically: the 95 % interval along
  that direction is wider than ±100 % of the values).

A parameter that a weak direction leaves uncertain by more than ±100 %
(|vₐ|·t/sₖ > :data:`MAX_RELATIVE_CI`, or any weight above :data:`INVOLVED`
in a structurally weak one) is not identifiable; of them, the data determine only the
combinations orthogonal to the weak directions, written in the original
units in reduced row-echelon form (first coefficient 1): on the 1-DOF
model, records at one caster length e give "C_m_alpha − 0.05·C_f_alpha".
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["INVOLVED", "MAX_RELATIVE_CI", "REL_THRESHOLD", "Identifiability", "analyse",
           "combination_text"]

Array = NDArray[np.float64]

#: A singular value below this fraction of the largest: structurally not identifiable.
REL_THRESHOLD = 1e-6
#: The 95 % interval along a direction wider than this (relative): not identifiable.
MAX_RELATIVE_CI = 1.0
#: Weights in a weak direction's unit singular vector at most this are numerical zeros.
INVOLVED = 1e-3


class Identifiability:
    """The covariance of θ (original units) and what is not identifiable."""

    def __init__(self, cov_theta: Array, cov_z: Array, ok: list[bool], reasons: list[str],
                 combinations: list[str], singular: Array) -> None:
        self.cov_theta = cov_theta
        self.cov_z = cov_z
        self.ok = ok
        self.reasons = reasons
        self.combinations = combinations
        self.singular = singular


def _fmt(c: float) -> str:
    return f"{c:.4g}"


def combination_text(names: Sequence[str], coeffs: Array) -> str:
    """"C_m_alpha − 0.05·C_f_alpha" from names and coefficients (first ±1)."""
    out = ""
    for name, c in zip(names, coeffs):
        if abs(c) < 1e-12:
            continue
        mag = abs(c)
        term = name if math.isclose(mag, 1.0, rel_tol=1e-9) else f"{_fmt(mag)}·{name}"
        if not out:
            out = ("−" if c < 0 else "") + term
        else:
            out += (" − " if c < 0 else " + ") + term
    return out or "0"


def _rref(M: Array) -> Array:
    M = np.array(M, dtype=float)
    rows, cols = M.shape
    r = 0
    for c in range(cols):
        if r == rows:
            break
        piv = r + int(np.argmax(np.abs(M[r:, c])))
        if abs(M[piv, c]) < 1e-10 * max(1.0, float(np.abs(M).max())):
            continue
        M[[r, piv]] = M[[piv, r]]
        M[r] /= M[r, c]
        for k in range(rows):
            if k != r:
                M[k] -= M[k, c] * M[r]
        r += 1
    return M[:r]


def analyse(Jw: Array, p: int, theta: Array, width: Array, lo: Array, hi: Array,
            names: Sequence[str], t_quantile: float) -> Identifiability:
    """Covariance and identifiability from the weighted Jacobian ``Jw`` (N, p + nuisance)
    by (u, x0) at the solution (see the module doc)."""
    Ju, Jx = Jw[:, :p], Jw[:, p:]
    if Jx.shape[1]:
        Q, R = np.linalg.qr(Jx)
        keep = np.abs(np.diag(R)) > 1e-12 * max(1.0, float(np.abs(np.diag(R)).max()))
        Q = Q[:, keep]
        Jp = Ju - Q @ (Q.T @ Ju)
    else:
        Jp = Ju
    scale = np.maximum(np.abs(theta), 1e-3 * width)
    Jrel = Jp * (scale / width)  # per relative change of each parameter
    _, s, Vt = np.linalg.svd(Jrel, full_matrices=False)
    smax = float(s[0]) if s.size and s[0] > 0 else 0.0
    weak = [k for k in range(s.size)
            if smax == 0 or s[k] < REL_THRESHOLD * smax
            or (s[k] == 0 or t_quantile / s[k] > MAX_RELATIVE_CI)]
    ok = [True] * p
    reasons = ["determined by these data"] * p
    combinations: list[str] = []
    if weak:
        # a parameter is in a weak direction when that direction alone leaves it uncertain
        # by more than ±100 % (95 %): |v_a|·t/s_k > MAX_RELATIVE_CI
        sets = []
        for k in weak:
            spread = np.abs(Vt[k]) * (t_quantile / s[k] if s[k] > 0 else np.inf)
            sets.append({a for a in range(p)
                         if abs(Vt[k, a]) > INVOLVED and
                         (spread[a] > MAX_RELATIVE_CI or s[k] < REL_THRESHOLD * smax)})
        Vw = Vt[weak]
        groups: list[set[int]] = []
        for g in sets:
            g = set(g)
            merged = [h for h in groups if h & g]
            for h in merged:
                groups.remove(h)
                g |= h
            if g:
                groups.append(g)
        for g in groups:
            idx = sorted(g)
            sub = np.array([Vw[j][idx] for j, g2 in enumerate(sets) if g2 & g])
            # the complement of the weak directions within the group (relative units)
            _, ss, vt = np.linalg.svd(sub, full_matrices=True)
            rank = int(np.sum(ss > 1e-8))
            comp = vt[rank:]
            group_names = [names[a] for a in idx]
            if comp.shape[0] == 0:
                text = ", ".join(group_names)
                for a in idx:
                    ok[a] = False
                    reasons[a] = (f"not determined by these data (within its bounds, "
                                  f"{'no combination of ' + text if len(idx) > 1 else 'it'} "
                                  "has a measurable effect)")
                combinations.extend(f"{nm}: not determined" for nm in group_names)
                continue
            coeffs = _rref(comp / scale[idx])  # functionals in original units
            texts = [combination_text(group_names, row) for row in coeffs]
            combinations.extend(texts)
            joined = " and ".join(texts)
            for a in idx:
                ok[a] = False
                reasons[a] = (f"only {joined} {'is' if len(texts) == 1 else 'are'} determined "
                              f"by these data ({', '.join(group_names)} cannot be separated)")
    # covariance in z (u and the nuisance), pseudo-inverse past the structural threshold
    A = Jw.T @ Jw
    try:
        U, sa, Vt2 = np.linalg.svd(A)
        inv = np.where(sa > 1e-14 * sa[0], 1.0 / np.where(sa > 0, sa, 1.0), 0.0)
        cov_z = (Vt2.T * inv) @ U.T
    except np.linalg.LinAlgError:
        cov_z = np.full(A.shape, np.nan)
    D = np.diag(width)
    cov_theta = D @ cov_z[:p, :p] @ D
    return Identifiability(cov_theta, cov_z, ok, reasons, combinations, s)
