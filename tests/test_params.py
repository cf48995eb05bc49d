"""Parameters: Table 1 defaults, validation messages, the flat --set namespace."""

import dataclasses
import math

import pytest

from mjflex.params import (
    BoomParams,
    HydraulicParams,
    ParamError,
    Params,
    SimParams,
    parse_assignments,
)


def test_table1_defaults():
    p = Params()
    b, h = p.boom, p.hydraulics
    assert (b.length, b.l1, b.l0, b.alpha, b.EI, b.mass) == (10.0, 1.0, 1.0, 0.0, 1.0e8, 468.0)
    assert (h.supply_pressure, h.flow_gain, h.leakage, h.oil_density) == (6e8, 0.0063, 3e-12, 900)
    assert (h.area_bore, h.area_rod) == (0.02, 0.01)
    assert b.payload == 400.0 and h.beta_e == 1.5e9  # Sec. 4 nominal values
    assert b.links == 10 and b.mount == "hub" and h.pressure_clamp is True


@pytest.mark.parametrize("cls", [BoomParams, HydraulicParams, SimParams])
def test_every_field_has_unit_and_source(cls):
    for f in dataclasses.fields(cls):
        assert f.metadata.get("unit"), f.name
        assert f.metadata.get("source"), f.name


@pytest.mark.parametrize(
    ("name", "value", "match"),
    [
        ("payload", -5.0, r"payload must be >= 0 kg, got -5"),
        ("mass", -1.0, r"mass must be > 0 kg, got -1"),
        ("mass", 0.0, r"mass must be > 0"),
        ("EI", 0.0, r"EI must be > 0 N·m², got 0"),
        ("EI", -1e8, r"EI must be > 0"),
        ("length", 0.0, r"length must be > 0"),
        ("area_bore", 0.0, r"area_bore must be > 0"),
        ("area_rod", -0.01, r"area_rod must be > 0"),
        ("area_rod", 0.02, r"area_rod must be < area_bore"),
        ("area_rod", 0.03, r"area_rod must be < area_bore"),
        ("beta_e", 0.0, r"beta_e must be > 0"),
        ("supply_pressure", 0.0, r"supply_pressure must be > tank_pressure"),
        ("supply_pressure", -1.0, r"supply_pressure must be > tank_pressure"),
        ("payload", math.nan, r"payload must be finite, got nan"),
        ("EI", math.inf, r"EI must be finite, got inf"),
        ("beta_e", -math.inf, r"beta_e must be finite"),
        ("leakage", math.nan, r"leakage must be finite"),
        ("links", 1, r"links must be an integer >= 2"),
        ("links", 2.5, r"links must be an integer"),
        ("mount", "wall", r"mount must be one of hub, beam, got 'wall'"),
        ("theta_max", 0.1, r"theta_max must be > theta_min"),
        ("timestep", 0.0, r"timestep must be > 0"),
        ("control_rate", 3000.0, r"control_rate must make"),
        ("pressure_clamp", 1, r"pressure_clamp must be true or false"),
    ],
)
def test_validation_names_field_and_value(name, value, match):
    with pytest.raises(ParamError, match=match):
        Params().replace(**{name: value})


def test_param_error_is_value_error():
    assert issubclass(ParamError, ValueError)


def test_unknown_name_lists_valid_ones():
    with pytest.raises(ParamError, match=r"unknown parameter 'paylod'; valid names: .*payload"):
        Params().replace(paylod=3)


def test_contract_names_exist():
    names = Params.field_names()
    for required in ("payload", "beta_e", "supply_pressure", "mount", "links", "EI",
                     "structural_damping", "control_rate"):
        assert required in names
    assert len(names) == len(set(names)), "flat --set names must be unique"


def test_replace_routes_by_name_and_keeps_the_rest():
    p = Params().replace(payload=600.0, beta_e=2e9, control_rate=5000.0)
    assert p.boom.payload == 600.0 and p.hydraulics.beta_e == 2e9 and p.sim.control_rate == 5000
    assert p.boom.EI == 1e8 and Params().boom.payload == 400.0
    assert p.flat()["payload"] == 600.0 and set(p.flat()) == set(Params.field_names())


def test_parse_assignments_types():
    kv = parse_assignments(["payload=600", "links=20", "mount=beam", "pressure_clamp=off"])
    assert kv == {"payload": 600.0, "links": 20, "mount": "beam", "pressure_clamp": False}
    assert isinstance(kv["links"], int)


@pytest.mark.parametrize(
    ("item", "match"),
    [("payload", r"NAME=VALUE"), ("=3", r"NAME=VALUE"),
     ("payload=abc", r"payload must be a number"),
     ("links=2.5", r"links must be an integer"), ("nosuch=1", r"unknown parameter 'nosuch'"),
     ("pressure_clamp=maybe", r"pressure_clamp must be true or false")],
)
def test_parse_assignments_errors(item, match):
    with pytest.raises(ParamError, match=match):
        parse_assignments([item])


def test_steps_per_tick():
    assert SimParams().steps_per_tick == 10
    assert SimParams(control_rate=5000.0).steps_per_tick == 2
