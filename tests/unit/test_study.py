"""Parameter studies against DESIGN.md §3's published row."""

import numpy as np
import pytest

from lagesh.analysis.stability.maps import stability_map
from lagesh.analysis.stability.study import (
    StudyAxis,
    iter_parameter_study,
    parameter_study,
    study_table,
)
from lagesh.analysis.sweep import GridAxis
from lagesh.errors import LageshInputError
from lagesh.models import GearParameters, get_model

E_AXIS = GridAxis("e", -0.1, 0.4, 501)
V_AXIS = GridAxis("V", 1.0, 200.0, 400)
PUBLISHED = [87.09, 76.48, 65.38, 54.47]


def test_reference_row():
    rows = StudyAxis("k_psi", (100000.0, 75000.0, 50000.0, 25000.0))
    s = parameter_study(get_model("1dof"), GearParameters(Fz=10000.0), E_AXIS, V_AXIS, rows)
    assert s.shape == (4, 1)
    np.testing.assert_allclose(s.stable_percent[:, 0], PUBLISHED, atol=0.2)
    share = s.stable_percent[:, 0]
    np.testing.assert_allclose(s.row_change_points[:, 0], np.diff(share))
    np.testing.assert_allclose(s.row_change_percent[:, 0], 100 * np.diff(share) / share[:-1])
    assert s.fixed["Fz"] == 10000.0 and "k_psi" not in s.fixed and "e" not in s.fixed
    d = s.as_dict()
    assert d["stable_percent"] == s.stable_percent.tolist()
    assert len(d["row_change_percent"]) == 3 and d["rows"]["name"] == "k_psi"


def test_columns_match_individual_maps_and_progress_is_monotone():
    x, y = GridAxis("e", -0.1, 0.4, 41), GridAxis("V", 1, 200, 30)
    rows, cols = StudyAxis("k_psi", (100000.0, 50000.0)), StudyAxis("Fz", (5000.0, 10000.0, 20000.0))
    gen = iter_parameter_study(get_model("2dof"), GearParameters(), x, y, rows, cols, "eigen")
    fractions = []
    while True:
        try:
            fractions.append(next(gen))
        except StopIteration as stop:
            s = stop.value
            break
    assert fractions == sorted(fractions) and fractions[-1] == pytest.approx(1.0)
    for i, k in enumerate(rows.values):
        for j, fz in enumerate(cols.values):
            m = stability_map(get_model("2dof"), GearParameters(k_psi=k, Fz=fz), x, y, "eigen")
            assert s.stable_percent[i, j] == m.stable_percent
            assert np.array_equal(s.maps[i][j].stable, m.stable)
    header, columns = study_table(s)
    assert header == ["k_psi", "Fz", "stable_percent", "row_change_percent", "row_change_points"]
    assert all(len(c) == 6 for c in columns)


@pytest.mark.parametrize(("text", "match"), [
    ("k_psi=", "NAME=v1"), ("k_psi=1,a", "comma-separated"), ("Iz=1,0", "out of range"),
    ("Q=1", "not a parameter of the 1dof model"), ("k_psi=1,1", "repeat"),
    ("k_psi=nan", "finite"),
])
def test_bad_axes(text, match):
    with pytest.raises(LageshInputError, match=match):
        StudyAxis.parse(text).check(get_model("1dof"))


def test_bad_combinations():
    x, y = GridAxis("e", -0.1, 0.4, 11), GridAxis("V", 1, 200, 11)
    with pytest.raises(LageshInputError, match="four different"):
        parameter_study(get_model("1dof"), GearParameters(), x, y, StudyAxis("e", (0.1,)))
    with pytest.raises(LageshInputError, match="at most"):
        parameter_study(get_model("1dof"), GearParameters(), GridAxis("e", 0, 1, 5000), GridAxis("V", 1, 2, 5000),
                        StudyAxis("k_psi", (1.0, 2.0)))
