"""Parameter set: DESIGN.md §1's table, and validation that names what is wrong."""

import math

import numpy as np
import pytest

from lagesh.errors import LageshInputError, ParameterError
from lagesh.models import (
    PARAMETER_SPECS,
    SPECS,
    GearParameters,
    derived_K,
    model_parameters,
    parse_assignment,
)

#: DESIGN.md §1: name → (unit, default, 2-DOF only).
TABLE = {
    "k_psi": ("Nm/rad", 100000, False),
    "c_psi": ("Nm s/rad", 50, False),
    "Iz": ("kg m²", 1, False),
    "K": ("Nm²/rad", -270, False),
    "Fz": ("N", 9000, False),
    "C_m_alpha": ("m/rad", -2, False),
    "C_f_alpha": ("1/rad", 20, False),
    "a": ("m", 0.1, False),
    "e": ("m", 0.05, False),
    "V": ("m/s", 100, False),
    "sigma": ("m", 0.3, False),
    "k_delta": ("Nm/rad", 6100000, True),
    "c_delta": ("Nm s/rad", 300, True),
    "Ix": ("kg m²", 600, True),
    "lg": ("m", 2.5, True),
}
#: Issue 2: Iz, Ix, sigma and V > 0; everything finite.
POSITIVE = {"Iz", "Ix", "sigma", "V"}
BAD_FOR_ALL = [math.nan, math.inf, -math.inf]
BAD_FOR_POSITIVE = [0.0, -0.0, -1e-300, -1.0, -1e6]


def test_table_matches_design_md():
    assert [s.name for s in PARAMETER_SPECS] == list(TABLE)
    defaults = GearParameters()
    for name, (unit, default, two_only) in TABLE.items():
        s = SPECS[name]
        assert s.unit == unit
        assert s.default == default
        assert getattr(defaults, name) == default
        assert s.positive is (name in POSITIVE)
        # The bundled model files state the same parameters.
        for model in ("1dof", "2dof") if not two_only else ("2dof",):
            assert model_parameters(model)[list(TABLE).index(name) if model == "2dof" else
                                           [n for n, v in TABLE.items() if not v[2]].index(name)] == s
        assert s.description
    assert [s.name for s in model_parameters("1dof")] == [n for n, v in TABLE.items() if not v[2]]
    assert [s.name for s in model_parameters("2dof")] == list(TABLE)
    # K's physical origin gives the default at the defaults
    assert derived_K(0.1, 20.0, 9000.0) == pytest.approx(-270.0)


def test_parameters_are_immutable():
    p = GearParameters()
    with pytest.raises(AttributeError):
        p.V = 3.0  # type: ignore[misc]
    q = p.replace(V=3.0)
    assert p.V == 100.0 and q.V == 3.0


def _check_message(exc: BaseException, name: str) -> None:
    msg = str(exc)
    assert name in msg
    assert "allowed" in msg
    assert "finite" in msg
    if name in POSITIVE:
        assert "> 0" in msg
    assert "\n" not in msg


@pytest.mark.parametrize("name", list(TABLE))
@pytest.mark.parametrize("bad", BAD_FOR_ALL)
def test_every_parameter_must_be_finite(name, bad):
    with pytest.raises(ParameterError) as info:
        GearParameters(**{name: bad})
    _check_message(info.value, name)
    with pytest.raises(ParameterError) as info:
        GearParameters().replace(**{name: bad})
    _check_message(info.value, name)
    with pytest.raises(ParameterError) as info:
        parse_assignment(f"{name}={bad}")
    _check_message(info.value, name)


@pytest.mark.parametrize("name", sorted(POSITIVE))
@pytest.mark.parametrize("bad", BAD_FOR_POSITIVE)
def test_positive_parameters_reject_zero_and_negatives(name, bad):
    with pytest.raises(ParameterError) as info:
        GearParameters(**{name: bad})
    _check_message(info.value, name)
    with pytest.raises(ParameterError) as info:
        parse_assignment(f"{name}={bad!r}")
    _check_message(info.value, name)
    # one bad element in a grid is enough
    with pytest.raises(ParameterError) as info:
        GearParameters(**{name: np.array([1.0, 2.0, bad])})
    _check_message(info.value, name)


@pytest.mark.parametrize("name", sorted(set(TABLE) - POSITIVE))
def test_other_parameters_accept_zero_and_negatives(name):
    for value in (0.0, -1.0, 1e6):
        assert getattr(GearParameters(**{name: value}), name) == value
        assert parse_assignment(f"{name}={value}") == (name, value)


@pytest.mark.parametrize("name", sorted(POSITIVE))
def test_positive_parameters_accept_tiny_positive(name):
    assert getattr(GearParameters(**{name: 1e-300}), name) == 1e-300


@pytest.mark.parametrize("text", ["foo=1", "v=100", "k_Psi=1", " =1"])
def test_unknown_names_are_rejected_with_the_allowed_list(text):
    with pytest.raises(ParameterError) as info:
        parse_assignment(text)
    msg = str(info.value)
    assert "allowed" in msg and "k_psi" in msg and "lg" in msg


def test_unknown_names_in_mappings_and_replace():
    with pytest.raises(ParameterError, match="unknown parameter 'speed'.*allowed.*V"):
        GearParameters.from_mapping({"speed": 10.0})
    with pytest.raises(ParameterError, match="unknown parameter 'speed'"):
        GearParameters().replace(speed=10.0)
    with pytest.raises(ParameterError, match="unknown parameter 'speed'"):
        GearParameters(speed=10.0)


@pytest.mark.parametrize("text", ["V", "V=", "V=abc", "V=1,5", "=3", "V:3"])
def test_malformed_assignments(text):
    with pytest.raises(LageshInputError) as info:
        parse_assignment(text)
    assert "allowed" in str(info.value)


def test_assignment_parses_numbers():
    assert parse_assignment("V=120") == ("V", 120.0)
    assert parse_assignment(" e = -1e-2 ") == ("e", -0.01)
    assert parse_assignment("Fz=5e4") == ("Fz", 50000.0)


def test_non_numbers_are_rejected():
    with pytest.raises(ParameterError, match="k_psi"):
        GearParameters(k_psi="stiff")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="V"):
        GearParameters(V=None)  # type: ignore[arg-type]


def test_scalar_dict_refuses_arrays():
    p = GearParameters(V=np.array([1.0, 2.0]))
    assert p.shape == (2,)
    with pytest.raises(ParameterError, match="V"):
        p.scalar_dict()
    from lagesh.models import fixed_values, get_model

    assert fixed_values(get_model("1dof"), GearParameters()) == {
        n: float(v[1]) for n, v in TABLE.items() if not v[2]
    }


@pytest.mark.parametrize("name", ["k_delta", "c_delta", "Ix", "lg"])
def test_two_dof_parameters_refused_for_the_one_dof_model(name):
    from lagesh.models import check_used_by, get_model

    check_used_by(get_model("2dof"), name)  # used there: no error
    with pytest.raises(ParameterError,
                       match=rf"^{name} is not a parameter of the 1dof model \(it is one of 2dof"):
        check_used_by(get_model("1dof"), name)


def test_core_refuses_a_map_over_a_parameter_the_model_ignores():
    from lagesh.analysis.stability.critical import critical_values
    from lagesh.analysis.stability.maps import stability_map
    from lagesh.analysis.sweep import GridAxis
    from lagesh.models import get_model

    with pytest.raises(ParameterError, match="lg"):
        stability_map(get_model("1dof"), GearParameters(), GridAxis("lg", 1, 3, 5),
                      GridAxis("V", 1, 200, 5))
    with pytest.raises(ParameterError, match="Ix"):
        critical_values(get_model("1dof"), GearParameters(), "Ix", 100, 900)


# --- the thesis's specs come from the bundled files -------------------------------------

#: THESIS_SPECS as they were written by hand in lagesh.models.parameters before the
#: bundled 1dof and 2dof files became their one definition (an independent reference).
HAND_WRITTEN_THESIS_SPECS = (
    ("k_psi", "torsional (yaw) spring rate", "Nm/rad", 100000.0, None),
    ("c_psi", "torsional damping constant", "Nm s/rad", 50.0, None),
    ("Iz", "yaw moment of inertia of the lower gear", "kg m²", 1.0, 0.0),
    ("K", "tread-width moment constant", "Nm²/rad", -270.0, None),
    ("Fz", "vertical (normal) tyre force", "N", 9000.0, None),
    ("C_m_alpha", "tyre self-aligning moment derivative (per Fz)", "m/rad", -2.0, None),
    ("C_f_alpha", "tyre side-force derivative (per Fz)", "1/rad", 20.0, None),
    ("a", "half contact length of the tyre", "m", 0.1, None),
    ("e", "caster length (trail)", "m", 0.05, None),
    ("V", "aircraft (rolling) speed", "m/s", 100.0, 0.0),
    ("sigma", "tyre relaxation length", "m", 0.3, 0.0),
    ("k_delta", "lateral (bending) spring rate", "Nm/rad", 6100000.0, None),
    ("c_delta", "lateral damping constant", "Nm s/rad", 300.0, None),
    ("Ix", "lateral moment of inertia", "kg m²", 600.0, 0.0),
    ("lg", "landing gear height", "m", 2.5, None),
)


def test_the_specs_read_from_the_files_are_the_hand_written_ones():
    from lagesh.models.parameters import THESIS_SPEC_MAP, THESIS_SPECS, ParameterSpec

    expected = tuple(ParameterSpec(name, description, unit, default, minimum, None)
                     for name, description, unit, default, minimum in HAND_WRITTEN_THESIS_SPECS)
    assert THESIS_SPECS == expected
    assert PARAMETER_SPECS == expected
    assert SPECS == THESIS_SPEC_MAP == {s.name: s for s in expected}
    assert all(type(s.default) is float for s in THESIS_SPECS)
    assert GearParameters().specs == {s.name: s for s in expected}  # the default set
    # Each is exactly the bundled file's: 1dof's eleven, 2dof's fifteen.
    assert model_parameters("2dof") == expected
    assert model_parameters("1dof") == expected[:11]


def test_binding_checks_a_value_again_only_where_the_specs_differ():
    from lagesh.models import get_model

    p = GearParameters(V=np.linspace(1.0, 200.0, 5), e=0.2)
    bound = get_model("1dof").bind(p)
    assert list(bound) == [s.name for s in model_parameters("1dof")]
    assert bound.V is p.V and bound.e == 0.2  # same spec: the value as it was
    # A spec that differs (a user file's bounds) checks the value again.
    from lagesh.models.spec import ParameterSpec

    strict = (ParameterSpec("V", "speed", "m/s", 150.0, 120.0),)
    with pytest.raises(ParameterError, match="V = 1 is out of range"):
        p.restricted(strict)
    assert p.replace(V=130.0).restricted(strict).as_dict() == {"V": 130.0}
    assert GearParameters(specs=()).restricted(strict).as_dict() == {"V": 150.0}
