"""The modes of a gear, named by what moves in them: yaw, lateral, fore-aft, tyre.

A pole alone does not say which physical mode it belongs to: the 2-DOF
model's ~53 Hz yaw (shimmy) mode and its ~16 Hz lateral mode can trade
places as the least-damped one (with an LQR they do). Each mode is named by
its **participation factors** p_i = |v_i·w_i| (right and left eigenvector
components, normalised to sum to 1): unlike eigenvector amplitudes they do
not depend on the states' units, so an angle, a rate and a tyre deflection
can be compared. States are grouped — a mechanical coordinate with its rate
(ψ with ψ'), each first-order state alone (the tyre deflection y₁), the
controller's states together — and the group with the largest share names
the mode.

The yaw mode — the coordinate ψ — is the shimmy mode. Figures of merit are
compared on it, so a controller that moves the lateral mode is not credited
with damping shimmy.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: The group of a controller's own states.
CONTROLLER = "controller"
#: What a coordinate is called when it names a mode.
COORDINATE_NAMES: dict[str, str] = {"psi": "yaw", "delta": "lateral", "beta": "fore-aft",
                                    "y1": "tyre", CONTROLLER: "controller"}
#: The coordinate whose mode is the shimmy mode.
SHIMMY_COORDINATE = "psi"
#: A pole is oscillatory when |Im λ| exceeds this fraction of max(1, |λ|max).
OSCILLATORY_RTOL = 1e-9


@dataclass(frozen=True)
class Mode:
    """One pole (the upper one of a complex pair) and what moves in it."""

    pole: complex  #: 1/s
    coordinate: str  #: the dominant group: a coordinate's or first-order state's name, or "controller"
    participation: float  #: that group's share of the participation factors (0…1)

    @property
    def oscillatory(self) -> bool:
        return self.pole.imag > 0

    @property
    def frequency_hz(self) -> float:
        """Damped frequency |Im λ|/2π (0 for a real pole)."""
        return abs(self.pole.imag) / (2 * math.pi)

    @property
    def damping_ratio(self) -> float:
        """ζ = −Re λ/|λ| (nan for a pole at the origin)."""
        r = abs(self.pole)
        return -self.pole.real / r if r > 0 else math.nan

    @property
    def name(self) -> str:
        """"yaw", "lateral", "fore-aft", "tyre", "controller", or the state's own name."""
        return COORDINATE_NAMES.get(self.coordinate, self.coordinate)

    def describe(self) -> str:
        """E.g. "yaw (ψ) mode 56.39 Hz, ζ = −0.0001"."""
        sym = {"psi": "ψ", "delta": "δ", "beta": "β", "y1": "y₁"}.get(self.coordinate, "")
        what = f"{self.name} ({sym}) mode" if sym else f"{self.name} mode"
        if self.oscillatory:
            return f"{what} {self.frequency_hz:.2f} Hz, ζ = {self.damping_ratio:.4f}"
        return f"{what}, real pole {self.pole.real:+.4g} 1/s"

    def as_dict(self) -> dict[str, object]:
        def num(x: float) -> float | None:
            return None if math.isnan(x) else float(x)

        return {"name": self.name, "coordinate": self.coordinate,
                "pole": [float(self.pole.real), float(self.pole.imag)],
                "frequency_hz": self.frequency_hz, "damping_ratio": num(self.damping_ratio),
                "participation": self.participation}


def identify_modes(A: ArrayLike, coordinates: Mapping[str, str],
                   state_names: Sequence[str]) -> tuple[Mode, ...]:
    """The modes of x' = A·x, least damped first (oscillatory ones before real ones at equal ζ).

    Parameters
    ----------
    A
        (n, n) state matrix; its first states are ``state_names``; any further
        states (a controller's) form one group, "controller".
    coordinates
        Mechanical coordinate → its rate state, e.g. {"psi": "dpsi", "delta": "ddelta"}.
    state_names
        Names of A's leading (plant) states.
    """
    A = np.asarray(A, dtype=float)
    if not np.all(np.isfinite(A)):
        raise ValueError("the state matrix has non-finite entries")
    n = A.shape[0]
    poles, vectors = np.linalg.eig(A)
    scale = max(1.0, float(np.max(np.abs(poles)))) if poles.size else 1.0
    share = _participation(vectors)
    groups = _groups(coordinates, state_names, n)
    modes = []
    for k, lam in enumerate(poles):
        if lam.imag < -OSCILLATORY_RTOL * scale:
            continue  # the lower member of a pair: its upper partner represents it
        lam = complex(lam.real, 0.0) if abs(lam.imag) <= OSCILLATORY_RTOL * scale else complex(lam)
        weight = {g: float(share[idx, k].sum()) for g, idx in groups.items()}
        best = max(weight, key=weight.__getitem__)
        modes.append(Mode(lam, best, weight[best]))
    return tuple(sorted(modes, key=_damping_key))


def _participation(vectors: NDArray[np.complex128]) -> NDArray[np.float64]:
    """(n, n) participation factors |v_ik·w_ki|, each column (mode) summing to 1.

    Falls back to normalised right-eigenvector magnitudes when the eigenvectors
    are (nearly) dependent — a defective matrix has no left eigenvectors to pair.
    """
    try:
        left = np.linalg.inv(vectors)
    except np.linalg.LinAlgError:
        left = None
    if left is not None and np.all(np.isfinite(left)) and np.linalg.cond(vectors) < 1e12:
        p = np.abs(vectors * left.T)
    else:
        p = np.abs(vectors)
    total = p.sum(axis=0)
    return p / np.where(total > 0, total, 1.0)


def _groups(coordinates: Mapping[str, str], state_names: Sequence[str],
            n: int) -> dict[str, NDArray[np.intp]]:
    """State indices of each group: coordinate + rate, each other plant state, the controller."""
    index = {name: i for i, name in enumerate(state_names)}
    groups: dict[str, list[int]] = {}
    grouped: set[int] = set()
    for coord, rate in coordinates.items():
        members = [index[s] for s in (coord, rate) if s in index]
        if members:
            groups[coord] = members
            grouped.update(members)
    for name, i in index.items():
        if i not in grouped and i < n:
            groups[name] = [i]
    if n > len(state_names):
        groups[CONTROLLER] = list(range(len(state_names), n))
    return {g: np.array(idx, dtype=np.intp) for g, idx in groups.items()}


def _damping_key(m: Mode) -> tuple[float, int, float]:
    z = m.damping_ratio
    return (z if not math.isnan(z) else -math.inf, 0 if m.oscillatory else 1, -m.pole.real)


def mode_of(modes: Sequence[Mode], coordinate: str = SHIMMY_COORDINATE) -> Mode | None:
    """The least-damped oscillatory mode dominated by ``coordinate`` (None if there is none)."""
    for m in modes:
        if m.oscillatory and m.coordinate == coordinate:
            return m
    return None


def least_damped_oscillatory(modes: Sequence[Mode]) -> Mode | None:
    """The oscillatory mode with the smallest damping ratio (None if none oscillates)."""
    return next((m for m in modes if m.oscillatory), None)


def poles_of(modes: Sequence[Mode]) -> NDArray[np.complex128]:
    """The poles behind ``modes`` (upper members of pairs only)."""
    return np.array([m.pole for m in modes], dtype=complex)
