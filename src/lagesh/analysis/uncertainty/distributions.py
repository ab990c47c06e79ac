"""Distributions of uncertain parameters: ``NAME=DIST``, checked, and sampled.

A DIST is one of

* ``uniform:LO:HI`` — uniform on [LO, HI] (LO = HI: the value itself);
* ``normal:MEAN:SD`` — normal (SD = 0: the value itself);
* ``pm:P%`` — uniform within ± P % of the parameter's current value (its
  ``--set`` or default value), i.e. ``uniform:v−|v|·P/100:v+|v|·P/100``.

Every value a distribution can produce must be one the parameter allows
(:class:`~lagesh.models.ParameterSpec` bounds, exclusive): a uniform range, or
a ± range, that reaches past a bound is **refused** — never clipped, which
would pile probability onto the bound. A normal has unbounded support, so a
normal of a bounded parameter is **truncated** at the bound (sampled exactly
from the truncated normal, by the inverse CDF) — but only where the part cut
off is negligible: the mean must lie at least :data:`NORMAL_MARGIN` standard
deviations inside every bound (the tail cut off is then at most 3·10⁻⁵);
otherwise it is refused. A wider spread of a bounded parameter is a
different distribution (a uniform range, or the normal of its logarithm)
that the user should choose knowingly.

Samples come from a scrambled Sobol' sequence (scipy.stats.qmc) in the unit
cube, mapped through each parameter's inverse CDF; normals use
:func:`scipy.special.ndtri`, the function behind ``scipy.stats.norm.ppf``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters
from lagesh.models.values import check_used_by

Array = NDArray[np.float64]
Kind = Literal["uniform", "normal"]

#: A normal of a bounded parameter must keep its mean this many SDs inside every bound.
NORMAL_MARGIN = 4.0
#: Sobol' points per sweep value or grid point: a power of two in this range.
MIN_SAMPLES, MAX_SAMPLES = 2, 1 << 22
DIST_SYNTAX = "uniform:LO:HI, normal:MEAN:SD or pm:P% (e.g. k_psi=pm:20%)"


@dataclass(frozen=True)
class ParameterDistribution:
    """How one uncertain parameter is distributed (values in the parameter's unit)."""

    name: str
    kind: Kind
    text: str  #: the DIST as given, e.g. ``"pm:20%"``
    low: float  #: uniform: the range; normal: the truncation bounds (±inf if none)
    high: float
    mean: float = math.nan  #: normal only
    sd: float = math.nan  #: normal only
    unit: str = ""

    @property
    def width(self) -> float:
        """HI − LO of a uniform, the SD of a normal: 0 for a fixed value."""
        return self.high - self.low if self.kind == "uniform" else self.sd

    @property
    def support(self) -> tuple[float, float]:
        """The values the samples can take (a normal's: ± :data:`NORMAL_MARGIN` SD shown
        as its practical range, within the truncation bounds)."""
        if self.kind == "uniform":
            return self.low, self.high
        return (max(self.low, self.mean - NORMAL_MARGIN * self.sd),
                min(self.high, self.mean + NORMAL_MARGIN * self.sd))

    def describe(self) -> str:
        """``"k_psi = pm:20% (uniform 80000…120000 Nm/rad)"``."""
        if self.kind == "uniform":
            shape = f"uniform {self.low:g}…{self.high:g}"
        else:
            shape = f"normal, mean {self.mean:g}, SD {self.sd:g}"
            cut = [f"{b:g}" for b in (self.low, self.high) if math.isfinite(b)]
            if cut and self.sd > 0:
                shape += f", truncated at {' and '.join(cut)}"
        unit = f" {self.unit}" if self.unit else ""
        return f"{self.name} = {self.text} ({shape}{unit})"

    def values(self, u: Array) -> Array:
        """The parameter values at unit-cube coordinates ``u`` (in [0, 1))."""
        from scipy.special import ndtr, ndtri

        u = np.asarray(u, dtype=float)
        if self.kind == "uniform":
            return self.low + (self.high - self.low) * u
        if self.sd == 0:
            return np.full(u.shape, self.mean)
        lo = ndtr((self.low - self.mean) / self.sd) if math.isfinite(self.low) else 0.0
        hi = ndtr((self.high - self.mean) / self.sd) if math.isfinite(self.high) else 1.0
        # Keep the inverse CDF off 0 and 1 (±inf) and the value off the excluded bounds.
        q = np.clip(lo + (hi - lo) * u, 2.0 ** -60, 1.0 - 2.0 ** -53)
        x = self.mean + self.sd * ndtri(q)
        return np.clip(x, np.nextafter(self.low, np.inf), np.nextafter(self.high, -np.inf))

    def as_dict(self) -> dict[str, object]:
        out: dict[str, object] = {"name": self.name, "distribution": self.text,
                                  "kind": self.kind, "unit": self.unit}
        if self.kind == "uniform":
            out |= {"low": self.low, "high": self.high}
        else:
            out |= {"mean": self.mean, "sd": self.sd,
                    "truncated_at": [b if math.isfinite(b) else None
                                     for b in (self.low, self.high)]}
        return out


def _number(text: str, what: str, given: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise LageshInputError(f"{given}: {what} {text!r} is not a number; "
                               f"allowed: {DIST_SYNTAX}") from None
    if not math.isfinite(value):
        raise LageshInputError(f"{given}: {what} must be finite, got {text!r}")
    return value


def _two_numbers(parts: list[str], what: tuple[str, str], example: str,
                 given: str) -> tuple[float, float]:
    """The two numbers of ``KIND:A:B`` (``what`` names them, ``example`` shows the form)."""
    kind = example.partition("=")[2].partition(":")[0]
    if len(parts) != 2:
        raise LageshInputError(f"{given}: write {kind}:{what[0]}:{what[1]}, e.g. {example}; "
                               f"allowed: {DIST_SYNTAX}")
    return _number(parts[0], what[0], given), _number(parts[1], what[1], given)


def parse_distribution(name: str, dist: str, model: GearModel,
                       params: GearParameters) -> ParameterDistribution:
    """``dist`` (``uniform:LO:HI``, ``normal:MEAN:SD``, ``pm:P%``) of parameter ``name``.

    Parameters
    ----------
    name
        A parameter of ``model``.
    dist
        The distribution, see the module doc.
    model
        The model (its parameter's bounds and unit).
    params
        The current values (``pm`` is about ``name``'s value in them).

    Raises
    ------
    LageshInputError
        Bad syntax, a negative width, or values the parameter does not allow.
    """
    check_used_by(model, name)
    s = model.spec(name)
    given = f"{name}={dist}"
    kind, _, rest = dist.strip().partition(":")
    kind = kind.strip().lower()
    parts = rest.split(":") if rest else []
    if kind == "pm":
        if len(parts) != 1 or not parts[0].strip().endswith("%"):
            raise LageshInputError(f"{given}: write pm:P% with the percent sign, e.g. "
                                   f"{name}=pm:20%; allowed: {DIST_SYNTAX}")
        p = _number(parts[0].strip()[:-1], "the percentage", given)
        if p < 0:
            raise LageshInputError(f"{given}: the percentage must be ≥ 0, got {p:g} %")
        value = float(model.bind(params).scalar_dict([name])[name])
        if value == 0 and p > 0:
            raise LageshInputError(
                f"{given}: ± {p:g} % of {name} = 0 is no range; give uniform:LO:HI instead")
        half = abs(value) * p / 100.0
        lo, hi = value - half, value + half
        out = ParameterDistribution(name, "uniform", dist.strip(), lo, hi, unit=s.unit)
    elif kind == "uniform":
        lo, hi = _two_numbers(parts, ("LO", "HI"), f"{name}=uniform:1:2", given)
        if lo > hi:
            raise LageshInputError(f"{given}: LO must be ≤ HI, got {lo:g} > {hi:g}")
        out = ParameterDistribution(name, "uniform", dist.strip(), lo, hi, unit=s.unit)
    elif kind == "normal":
        mean, sd = _two_numbers(parts, ("MEAN", "SD"), f"{name}=normal:1:0.1", given)
        if sd < 0:
            raise LageshInputError(f"{given}: SD must be ≥ 0, got {sd:g}")
        lo = -math.inf if s.minimum is None else float(s.minimum)
        hi = math.inf if s.maximum is None else float(s.maximum)
        out = ParameterDistribution(name, "normal", dist.strip(), lo, hi, mean, sd, s.unit)
    else:
        raise LageshInputError(f"{given}: unknown distribution {kind!r}; allowed: {DIST_SYNTAX}")
    _check_allowed(out, s.allows, s.allowed, given)
    return out


def _check_allowed(d: ParameterDistribution, allows: object, allowed: str, given: str) -> None:
    """Refuse a distribution that produces values the parameter does not take."""
    unit = f" ({d.unit})" if d.unit else ""
    if d.kind == "uniform":
        for end, v in (("LO", d.low), ("HI", d.high)):
            if not allows(v):  # type: ignore[operator]
                what = "the range" if d.text.lower().startswith("uniform") else "the ± range"
                raise LageshInputError(f"{given}: {what} reaches {d.name} = {v:g}; allowed: "
                                       f"{allowed}{unit}")
        return
    if not allows(d.mean):  # type: ignore[operator]
        raise LageshInputError(f"{given}: the mean {d.mean:g} is not allowed; allowed: "
                               f"{allowed}{unit}")
    for bound in (d.low, d.high):
        if math.isfinite(bound) and abs(d.mean - bound) < NORMAL_MARGIN * d.sd:
            from scipy.special import ndtr

            mass = float(ndtr(-abs(d.mean - bound) / d.sd))
            raise LageshInputError(
                f"{given}: this normal reaches {d.name} = {bound:g} with probability "
                f"{100 * mass:.2g} %; allowed: {allowed}{unit}, and a normal's mean must be at "
                f"least {NORMAL_MARGIN:g} SD inside the allowed values (the tail beyond is cut "
                f"off); give a smaller SD, or a uniform range")


def parse_vary(text: str, model: GearModel, params: GearParameters) -> ParameterDistribution:
    """Parse ``NAME=DIST`` (see :func:`parse_distribution`)."""
    name, sep, dist = text.partition("=")
    if not sep or not name.strip() or not dist.strip():
        raise LageshInputError(f"{text!r} is not NAME=DIST; DIST: {DIST_SYNTAX}")
    return parse_distribution(name.strip(), dist, model, params)


def check_variations(varied: Sequence[ParameterDistribution], excluded: Sequence[str] = (),
                     role: str = "the swept parameter") -> None:
    """Refuse no variation, one parameter varied twice, or varying one of ``excluded``
    (the swept parameter, a map's axes: ``role`` says which)."""
    if not varied:
        raise LageshInputError(f"give at least one uncertain parameter (NAME=DIST; {DIST_SYNTAX})")
    seen: set[str] = set()
    for d in varied:
        if d.name in seen:
            raise LageshInputError(f"{d.name} is varied twice; give one distribution each")
        seen.add(d.name)
        if d.name in excluded:
            raise LageshInputError(f"{d.name} is {role}, so it cannot also be varied; "
                                   "vary another parameter")


def check_samples(samples: int) -> int:
    """Return ``samples`` if it is a power of two in [MIN_SAMPLES, MAX_SAMPLES], else raise.

    Sobol' points keep their balance (each dyadic box of the unit cube gets
    its share) only in blocks of powers of two.
    """
    n = int(samples)
    if n < MIN_SAMPLES or n > MAX_SAMPLES:
        raise LageshInputError(f"samples = {n}; allowed: a power of 2 from {MIN_SAMPLES} to "
                               f"{MAX_SAMPLES:,} (Sobol' points)")
    if n & (n - 1):
        lo = 1 << (n.bit_length() - 1)
        raise LageshInputError(f"samples = {n} is not a power of 2 (Sobol' points are balanced "
                               f"only then); use {lo} or {2 * lo}")
    return n


def sobol_points(dimension: int, samples: int, seed: int) -> Array:
    """``samples`` × ``dimension`` points of a scrambled, seeded Sobol' sequence in [0, 1)."""
    from scipy.stats import qmc

    check_samples(samples)
    try:
        engine = qmc.Sobol(d=dimension, scramble=True, rng=seed)
    except TypeError:  # scipy < 1.15 names the generator ``seed``
        engine = qmc.Sobol(d=dimension, scramble=True, seed=seed)
    return engine.random_base2(int(samples).bit_length() - 1)


def check_seed(seed: int) -> int:
    if not 0 <= int(seed) < 2 ** 63:
        raise LageshInputError(f"seed = {seed}; allowed: an integer from 0 to 2**63 - 1")
    return int(seed)


@dataclass(frozen=True)
class CorrelatedNormal:
    """Jointly normal parameters — a fit's estimates with their covariance — each truncated
    at its parameter's bounds.

    ``cov`` = S·R·S (S the standard errors, R the correlation). Sampled from unit-cube
    coordinates by the sequential (GHK) construction: with the Cholesky factor L of
    ``cov``, x_j = mean_j + Σ_{k<j} L_jk·z_k + L_jj·z_j, each z_j drawn by the inverse
    CDF from the standard normal truncated so that x_j stays inside its bounds given the
    z_k before it. Without bounds in reach that is exactly the correlated normal; as for
    :class:`ParameterDistribution`'s normals, every mean must lie at least
    :data:`NORMAL_MARGIN` standard deviations inside its bounds, so that the part cut off
    (and the difference of the sequential truncation from the truncated joint normal)
    is negligible.
    """

    names: tuple[str, ...]
    mean: Array  #: (p,)
    cov: Array  #: (p, p)
    low: Array  #: (p,) truncation bounds (−inf if none)
    high: Array  #: (p,) (+inf if none)
    units: tuple[str, ...] = ()
    source: str = ""  #: where it came from (a fit's JSON file)

    @property
    def sd(self) -> Array:
        return np.sqrt(np.diag(self.cov))

    @property
    def name(self) -> str:
        """The group as one uncertain input: ``"k_psi+c_psi+sigma"``."""
        return "+".join(self.names)

    @property
    def text(self) -> str:
        """Where it came from, as a DIST is shown: ``"fit:fit.json"``."""
        return f"fit:{self.source}" if self.source else "fit"

    @property
    def kind(self) -> str:
        return "correlated normal"

    @property
    def correlation(self) -> Array:
        s = self.sd
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(np.outer(s, s) > 0, self.cov / np.outer(s, s), np.eye(s.size))

    def _factor(self) -> Array:
        p = self.mean.size
        scale = np.where(self.sd > 0, self.sd, 1.0)
        corr = self.cov / np.outer(scale, scale)
        # A correlation of exactly ±1 (a fit that pins a combination) is only semi-definite.
        for jitter in (0.0, 1e-12, 1e-9):
            try:
                return np.linalg.cholesky(corr + jitter * np.eye(p)) * scale[:, None]
            except np.linalg.LinAlgError:
                continue
        raise LageshInputError(f"{self.source or 'the covariance'}: the correlation matrix is "
                               "not positive semi-definite; allowed: a fit's correlation matrix")

    def values(self, u: Array) -> Array:
        """(N, p) parameter values at unit-cube coordinates ``u`` (N, p) in [0, 1)."""
        from scipy.special import ndtr, ndtri

        u = np.atleast_2d(np.asarray(u, dtype=float))
        n, p = u.shape
        if p != self.mean.size:
            raise LageshInputError(f"{p} coordinates for {self.mean.size} parameters")
        L = self._factor()
        z = np.zeros((n, p))
        x = np.zeros((n, p))
        for j in range(p):
            centre = self.mean[j] + z[:, :j] @ L[j, :j]
            d = L[j, j]
            if d <= 0:
                x[:, j] = centre
                continue
            lo = ndtr((self.low[j] - centre) / d) if math.isfinite(self.low[j]) else 0.0
            hi = ndtr((self.high[j] - centre) / d) if math.isfinite(self.high[j]) else 1.0
            q = np.clip(lo + (hi - lo) * u[:, j], 2.0 ** -60, 1.0 - 2.0 ** -53)
            z[:, j] = ndtri(q)
            x[:, j] = np.clip(centre + d * z[:, j], np.nextafter(self.low[j], np.inf),
                              np.nextafter(self.high[j], -np.inf))
        return x

    def describe(self) -> str:
        """``"k_psi, c_psi from fit.json (correlated normal, SD 312, 1.2 Nm/rad, …)"``."""
        sds = ", ".join(f"{n} {m:g} ± {s:.3g}" for n, m, s in zip(self.names, self.mean, self.sd))
        return f"{sds} ({'from ' + self.source + ', ' if self.source else ''}correlated normal)"

    def as_dict(self) -> dict[str, object]:
        return {"names": list(self.names), "kind": "correlated normal", "source": self.source,
                "mean": self.mean.tolist(), "sd": self.sd.tolist(),
                "correlation": self.correlation.tolist(),
                "truncated_at": [[b if math.isfinite(b) else None for b in pair]
                                 for pair in zip(self.low.tolist(), self.high.tolist())]}


def correlated_normal_from_fit(doc: object, model: GearModel, source: str = "the fit"
                               ) -> CorrelatedNormal:
    """The fitted parameters' estimated distribution from a ``lagesh fit --json`` document:
    mean the values, covariance from ``std_error`` and ``correlation`` (rows in the order of
    ``free``), truncated at each parameter's bounds.

    Raises
    ------
    LageshInputError
        Not a fit document, another model's, a parameter without a standard error (not
        identifiable), a mean closer than :data:`NORMAL_MARGIN` SD to a bound.
    """
    if not isinstance(doc, dict) or not isinstance(doc.get("parameters"), dict) \
            or "correlation" not in doc:
        raise LageshInputError(f"{source}: not a lagesh fit document (it needs \"parameters\" "
                               "and \"correlation\", as lagesh fit --json writes)")
    fitted_model = doc.get("model")
    if fitted_model is not None and fitted_model != model.name:
        raise LageshInputError(f"{source}: a fit of the {fitted_model} model, not {model.name}; "
                               f"give --model {fitted_model}")
    estimates: dict[str, object] = doc["parameters"]
    names = list(doc.get("free") or estimates)
    if sorted(names) != sorted(estimates):
        raise LageshInputError(f"{source}: \"free\" and \"parameters\" name different "
                               "parameters")
    check_used_by(model, *names)
    mean, sd = [], []
    for name in names:
        e = estimates[name]
        value = e.get("value") if isinstance(e, dict) else None
        se = e.get("std_error") if isinstance(e, dict) else None
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise LageshInputError(f"{source}: {name} has no finite value")
        if not isinstance(se, (int, float)) or not math.isfinite(se) or se < 0:
            raise LageshInputError(f"{source}: {name} has no standard error (the fit found it "
                                   "not identifiable); refit with data that determine it, or "
                                   "--vary it with a distribution of your own")
        mean.append(float(value))
        sd.append(float(se))
    try:
        corr = np.array(doc["correlation"], dtype=float)
    except (TypeError, ValueError):
        raise LageshInputError(f"{source}: \"correlation\" is not a matrix of numbers") from None
    p = len(names)
    if corr.shape != (p, p) or not np.all(np.isfinite(corr)):
        raise LageshInputError(f"{source}: \"correlation\" must be a finite {p} × {p} matrix "
                               "(one row per free parameter)")
    if not np.allclose(np.diag(corr), 1.0, atol=1e-6) or np.any(abs(corr) > 1.0 + 1e-9) \
            or not np.allclose(corr, corr.T, atol=1e-6):
        raise LageshInputError(f"{source}: \"correlation\" is no correlation matrix (it needs "
                               "ones on the diagonal, symmetric entries within [-1, 1])")
    corr = 0.5 * (corr + corr.T)
    s = np.array(sd)
    specs = [model.spec(n) for n in names]
    low = np.array([-math.inf if sp.minimum is None else float(sp.minimum) for sp in specs])
    high = np.array([math.inf if sp.maximum is None else float(sp.maximum) for sp in specs])
    out = CorrelatedNormal(tuple(names), np.array(mean), np.outer(s, s) * corr, low, high,
                           tuple(sp.unit for sp in specs), source)
    out._factor()  # refuses a correlation that is no correlation
    for j, sp in enumerate(specs):
        if not sp.allows(mean[j]):
            raise LageshInputError(f"{source}: {names[j]} = {mean[j]:g} is not allowed; "
                                   f"allowed: {sp.allowed}")
        for bound in (low[j], high[j]):
            if math.isfinite(bound) and abs(mean[j] - bound) < NORMAL_MARGIN * sd[j]:
                raise LageshInputError(
                    f"{source}: {names[j]} = {mean[j]:g} ± {sd[j]:.3g} reaches its bound "
                    f"{bound:g}; allowed: a mean at least {NORMAL_MARGIN:g} SD inside "
                    f"{sp.allowed} (the tail beyond is cut off)")
    return out


def read_fit(path: str, model: GearModel) -> CorrelatedNormal:
    """:func:`correlated_normal_from_fit` of the ``lagesh fit --json`` file ``path``.

    Raises
    ------
    LageshInputError
        The file cannot be read, is not JSON, or is no fit of ``model`` (see
        :func:`correlated_normal_from_fit`).
    """
    import json

    try:
        with open(path, encoding="utf-8") as fh:
            doc = json.load(fh)
    except OSError as exc:
        raise LageshInputError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise LageshInputError(f"{path}: not JSON ({exc}); allowed: the document "
                               "lagesh fit --json writes") from None
    return correlated_normal_from_fit(doc, model, str(path))
