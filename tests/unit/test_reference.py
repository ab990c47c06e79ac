"""DESIGN.md §3's reference numbers: the thesis's published stable shares and points."""

import numpy as np
import pytest

from lagesh.analysis.stability.maps import stability_map
from lagesh.analysis.stability.verdict import point_stability
from lagesh.analysis.sweep import GridAxis
from lagesh.models import GearParameters, get_model

E_AXIS = GridAxis("e", -0.1, 0.4, 501)
V_AXIS = GridAxis("V", 1.0, 200.0, 400)


@pytest.mark.parametrize("method", ["routh", "eigen"])
@pytest.mark.parametrize(
    ("k_psi", "published"), [(100000, 87.09), (75000, 76.48), (50000, 65.38), (25000, 54.47)]
)
def test_published_stable_share(k_psi: float, published: float, method: str) -> None:
    params = GearParameters(Fz=10000.0, k_psi=k_psi)
    result = stability_map(get_model("1dof"), params, E_AXIS, V_AXIS, method)
    assert result.n_points == 501 * 400
    assert abs(result.stable_percent - published) <= 0.2


@pytest.mark.parametrize(("V", "stable"), [(120.0, False), (85.0, True)])
def test_published_points(V: float, stable: bool) -> None:
    ps = point_stability(get_model("1dof"), GearParameters(k_psi=100000.0, e=0.1325, V=V))
    assert ps.stable is stable
    assert ps.routh_stable is stable
    assert (ps.max_real < 0) is stable
    assert np.isfinite(ps.shimmy_frequency)
