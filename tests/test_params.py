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
        ("mass", -1.0, r"mass must be > 0 kg, got -1; accepted range \(0, 1e\+06\] kg$"),
        ("mass", 0.0, r"mass must be > 0"),
        ("mass", 2e6, r"mass must be <= 1e\+06 kg, got 2e\+06"),
        ("EI", 0.0, r"EI must be >= 0.01 N·m², got 0"),
        ("EI", -1e8, r"EI must be >= 0.01"),
        ("length", 0.0, r"length must be >= 0.1 m"),
        ("area_bore", 0.0, r"area_bore must be >= 1e-06"),
        ("area_rod", -0.01, r"area_rod must be >= 1e-07"),
        ("area_rod", 0.02, r"area_rod must be < area_bore"),
        ("area_rod", 0.03, r"area_rod must be < area_bore"),
        ("beta_e", 0.0, r"beta_e must be >= 1e\+07 Pa \(below it the oil is not a liquid"),
        ("supply_pressure", 0.0, r"supply_pressure must be >= 100000 Pa"),
        ("supply_pressure", -1.0, r"supply_pressure must be >= 100000 Pa"),
        ("leakage", 1.0, r"^leakage must be <= 1e-09 m⁵/\(N·s\), got 1; accepted range"),
        ("payload", math.nan, r"payload must be finite, got nan"),
        ("EI", math.inf, r"EI must be finite, got inf"),
        ("beta_e", -math.inf, r"beta_e must be finite"),
        ("leakage", math.nan, r"leakage must be finite"),
        ("links", 1, r"links must be an integer >= 2"),
        ("links", 2.5, r"links must be an integer"),
        ("mount", "wall", r"mount must be one of hub, beam, got 'wall'"),
        ("theta_max", 0.1, r"theta_max must be > theta_min"),
        ("timestep", 0.0, r"timestep must be >= 1e-07 s"),
        ("control_rate", 3000.0, r"control_rate must make"),
        ("pressure_clamp", 1, r"pressure_clamp must be true or false"),
        ("valve_model", "fast",
         r"valve_model must be one of ideal, first_order, second_order, got 'fast'"),
        ("valve_model", "secondorder", r"did you mean 'second_order'"),
        ("valve_bandwidth", 0.0, r"valve_bandwidth must be >= 0.1 Hz, got 0"),
        ("valve_damping", 0.0, r"valve_damping must be >= 0.01"),
        ("spool_max", 0.0, r"spool_max must be >= 1e-06 m"),
        ("valve_deadband", 1e-3, r"valve_deadband must be < spool_max \(0.001 m\), got 0.001"),
        ("valve_deadband", -1e-5, r"valve_deadband must be >= 0 m"),
        ("relief_pressure", -1.0, r"relief_pressure must be >= 0 Pa, got -1"),
        ("relief_gain", 0.0, r"relief_gain must be > 0 m³/\(s·Pa\)"),
        ("pump_flow", -1e-3, r"pump_flow must be >= 0 m³/s, got -0.001"),
        ("supply_volume", 0.0, r"supply_volume must be >= 1e-06 m³"),
        ("main_relief_gain", -1.0, r"main_relief_gain must be > 0"),
        ("friction_coulomb", -1.0, r"friction_coulomb must be >= 0 N"),
        ("friction_viscous", math.inf, r"friction_viscous must be finite"),
        ("stribeck_velocity", 0.0, r"stribeck_velocity must be >= 1e-06 m/s"),
        ("friction_smoothing", 0.0, r"friction_smoothing must be >= 1e-07 m/s"),
        ("end_stop_stiffness", -1.0, r"end_stop_stiffness must be >= 0 N/m"),
        ("end_stop_damping", math.nan, r"end_stop_damping must be finite"),
        ("counterbalance", 1, r"counterbalance must be true or false"),
        ("counterbalance_pilot_ratio", 0.0, r"counterbalance_pilot_ratio must be >= 0.1"),
        ("counterbalance_band", 0.0, r"counterbalance_band must be > 0 Pa"),
    ],
)
def test_validation_names_field_and_value(name, value, match):
    with pytest.raises(ParamError, match=match):
        Params().replace(**{name: value})


def test_param_error_is_value_error():
    assert issubclass(ParamError, ValueError)


def test_unknown_name_gets_a_suggestion_not_the_list():
    with pytest.raises(ParamError) as info:
        Params().replace(paylod=3)
    assert str(info.value) == ("unknown parameter 'paylod'; did you mean 'payload'? "
                               "(`mjflex params` lists every name with its unit)")
    with pytest.raises(ParamError) as info:
        Params().replace(xyzzy=3)
    assert str(info.value) == ("unknown parameter 'xyzzy'; (`mjflex params` lists every name "
                               "with its unit)")


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        # not a liquid / stiffer than steel
        ({"beta_e": 1.0}, r"beta_e must be >= 1e\+07 Pa \(below it the oil is not a "
                          r"liquid.*got 1; accepted range \[1e\+07, 1e\+11\] Pa$"),
        ({"beta_e": 5e11}, r"beta_e must be <= 1e\+11 Pa \(above it the oil would be stiffer than "
                           r"the cylinder's steel"),
        # the chamber's leakage time constant below 10 physics steps
        ({"leakage": 1e-9}, r"^leakage must be <= 3.33e-10 m⁵/\(N·s\) here: above it the "
                            r"chamber's leakage time constant .* = 0.000333 s would be shorter "
                            r"than 10 physics steps"),
        # a boom that cannot carry itself / the payload
        ({"EI": 1e5}, r"^EI must be >= 1.88e\+06 N·m² for this boom \(mass 468 kg, payload "
                         r"400 kg, length 10 m\): below it .* more than 10% of its length"),
        ({"payload": 1e30}, r"^payload must be <= 100000 kg \(100 t"),
        ({"mass": 1e5}, r"^mass must be <= .* kg for this boom \(EI 1e\+08 N·m²"),
        # the first bending mode not resolved by the timestep
        ({"EI": 1e12}, r"^EI must be <= 9.46e\+11 N·m² at mass 468 kg, length 10 m and timestep "
                       r"0.0001 s: above it the boom's first bending mode"),
        ({"mass": 1e-3}, r"^mass must be >= 0.0494 kg at EI 1e\+08"),
        # informational only
        ({"oil_density": 850.0}, r"^oil_density is informational .* no equation of the model "
                                 r"uses it.*got 850$"),
        ({"oil_density": 0.0}, r"^oil_density must be > 0 kg/m³, got 0$"),
    ],
)
def test_physically_meaningless_values_are_refused_with_the_reason(overrides, match):
    with pytest.raises(ParamError, match=match):
        Params().replace(**overrides)


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        # the timestep typed: blamed, not control_rate
        ({"timestep": 0.01}, r"^timestep must be <= the control tick 1/control_rate \(0.001 s at "
                             r"control_rate 1000 Hz\), got 0.01$"),
        ({"timestep": 3e-4}, r"^timestep must divide the control tick 1/control_rate \(0.001 s\) "
                             r"into a whole number of physics steps, got 0.0003$"),
        ({"control_rate": 3000.0}, r"^control_rate must make 1/\(control_rate\*timestep\)"),
        ({"area_bore": 0.005}, r"^area_bore must be > area_rod \(0.01 m²\), got 0.005$"),
        ({"area_rod": 0.03}, r"^area_rod must be < area_bore \(0.02 m²\), got 0.03$"),
        ({"theta_min": 2.0}, r"^theta_min must be < theta_max"),
        ({"length": 0.5}, r"^length must be > l1 \(1 m\), got 0.5$"),
        ({"spool_max": 1e-5, "valve_deadband": 1e-4}, r"^valve_deadband must be < spool_max"),
        ({"dead_volume": 2e-6}, r"^dead_volume must be >= 4.5e-06 m³ at leakage 3e-12"),
        ({"mass": 1e-3, "timestep": 5e-5}, r"^mass must be >= "),
    ],
)
def test_a_refusal_names_the_parameter_that_was_set(overrides, match):
    with pytest.raises(ParamError, match=match):
        Params().replace(**overrides)


def test_the_tank_pressure_typed_is_blamed():
    with pytest.raises(ParamError, match=r"^tank_pressure must be < supply_pressure \(5e\+06 Pa\), "
                                         r"got 6e\+06$"):
        Params().replace(supply_pressure=5e6).replace(tank_pressure=6e6)


def test_the_parameter_set_last_is_blamed():
    with pytest.raises(ParamError, match=r"^spool_max must be > valve_deadband \(0.0001 m\), "
                                         r"got 5e-05$"):
        Params().replace(valve_deadband=1e-4).replace(spool_max=5e-5)


def test_repeated_assignment_is_refused():
    with pytest.raises(ParamError, match=r"^--set payload given twice \(200.0 and 300.0\): "
                                         r"give it once$"):
        parse_assignments(["payload=200", "payload=300"])


def test_the_edges_of_the_accepted_ranges_are_accepted():
    Params().replace(beta_e=1e7)
    Params().replace(beta_e=1e11)
    Params().replace(payload=1e5, EI=1e9)
    Params().replace(oil_density=900.0)
    Params().replace(leakage=3.3e-10)
    Params().replace(timestep=0.005, control_rate=200.0)  # diverges at run time (tested there)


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


def test_cross_field_checks_of_the_crane_hydraulics():
    with pytest.raises(ParamError,
                       match=r"friction_static must be >= friction_coulomb \(5000 N\), got 4000"):
        Params().replace(friction_coulomb=5e3, friction_static=4e3)
    with pytest.raises(ParamError, match=r"relief_pressure must be 0 \(none\) or > tank_pressure"):
        Params().replace(tank_pressure=1e5, relief_pressure=5e4)
    with pytest.raises(ParamError, match=r"valve_deadband must be < spool_max \(0.0005 m\)"):
        Params().replace(spool_max=5e-4, valve_deadband=6e-4)
    Params().replace(friction_coulomb=5e3, friction_static=5e3, relief_pressure=0.0)  # accepted


def test_crane_defaults_are_the_papers_idealisation():
    # ideal valve, no overlap, no relief, ideal supply, no friction; end stops on.
    h = Params().hydraulics
    assert (h.valve_model, h.valve_deadband, h.relief_pressure, h.pump_flow) == \
        ("ideal", 0.0, 0.0, 0.0)
    assert (h.friction_coulomb, h.friction_static, h.friction_viscous) == (0.0, 0.0, 0.0)
    assert h.counterbalance is False and h.spool_max == 1e-3
    assert h.end_stop_stiffness > 0 and h.end_stop_damping > 0


def test_parse_assignments_of_crane_fields():
    kv = parse_assignments(["valve_model=second_order", "counterbalance=on", "pump_flow=6e-3"])
    assert kv == {"valve_model": "second_order", "counterbalance": True, "pump_flow": 6e-3}
    assert Params().replace(**kv).hydraulics.valve_model == "second_order"
