"""Parameter presets: ``paper`` (Table 1 as printed) and ``realistic`` (a crane as built).

A preset is a flat set of ``--set`` overrides (:data:`PRESETS`), applied to the defaults before any
``--set`` of the command line; every ``realistic`` value carries its source
(:data:`PRESET_SOURCES`: a data-sheet class, a handbook or a design rule, and the arithmetic of
what is derived). ``paper`` changes nothing: the defaults are the paper's idealisation (ideal
valve, no overlap, no relief, ideal supply, no friction), with the end stops on, which act only
at a stroke end.

The ``realistic`` valve is sized so that 30 -> 60 deg takes 1-2 s with the valve held fully open
(:func:`mjflex.hydraulics.sizing.rigid_arm_move_time`: 1.48 / 1.53 / 1.56 s for 0 / 400 /
600 kg; the ``paper`` preset's 600 MPa supply does it in 0.066 s). Holding 600 kg anywhere in
15-90 deg stays below the supply and the port reliefs, and the counterbalance setting is 1.3x the
largest load-induced bore pressure (tested in ``tests/test_crane_hydraulics.py``).

This module imports only :mod:`mjflex.params` (no numerical stack): the CLI can list presets fast.
"""

from __future__ import annotations

import math
from typing import Any

from mjflex._text import suggest
from mjflex.params import ParamError, Params

__all__ = ["PRESETS", "PRESET_SOURCES", "preset_params", "preset_sources",
           "REALISTIC_VALVE_RATING"]

# The realistic valve's data-sheet rating: (Q_N [m³/s], Δp_N [Pa], per land?). A pilot-operated
# proportional valve of size 10 (ISO 4401-05), rated 60 L/min at 5 bar per land, i.e.
# 60 * √7 = 159 L/min at 35 bar per land (70 bar across the valve).
REALISTIC_VALVE_RATING = (60.0 / 60000.0, 5.0e5, True)
_SPOOL_MAX = 1.0e-3      # m, the model's spool coordinate (the paper controller's limit)
_DEADBAND = 1.0e-4       # m, 10 % overlap
# k_q = Q_N / ((x_max − d) √Δp_land)   (mjflex.hydraulics.sizing.flow_gain_from_rating)
_FLOW_GAIN = REALISTIC_VALVE_RATING[0] / ((_SPOOL_MAX - _DEADBAND) * math.sqrt(5.0e5))
_PUMP_FLOW = 400.0 / 60000.0   # m³/s

# (name, value, source), in the order of params.py.
_REALISTIC: tuple[tuple[str, Any, str], ...] = (
    ("supply_pressure", 25.0e6,
     "Pa: 25 MPa, system pressure of a loader/knuckle-boom crane (mobile cranes run "
     "16-35 MPa); holding 600 kg at 15° needs P1 = 11.0 MPa null-balanced, 4.0 MPa rod at tank"),
    ("flow_gain", _FLOW_GAIN,
     "m²/(s·√Pa): 1.571e-3 = Q_N / ((x_max − d) √Δp) of a size-10 pilot-operated proportional "
     "valve (class of Moog D681, Rexroth 4WRTE 10 / 4WRVE 10) rated 60 L/min at 5 bar per land "
     "(159 L/min at 35 bar per land); sized (mjflex.hydraulics.sizing) for 30 -> 60° fully open "
     "in 1.48-1.56 s at 0-600 kg"),
    ("beta_e", 1.0e9,
     "Pa: 1.0e9, hoses and entrained air lower the oil's ~1.5 GPa; handbooks design with "
     "0.7-1.0 GPa (Merritt, Hydraulic Control Systems, 1967); Table 1's lower bound"),
    ("dead_volume", 2.0e-3,
     "m³: 2 L per chamber: 0.5 L at the cylinder end plus ~3 m of DN25 hose (1.5 L) between "
     "valve block and port"),
    ("valve_model", "second_order",
     "second_order: a proportional valve's spool position loop (electrical feedback) responds "
     "as a 2nd-order lag (Merritt 1967; Jelali & Kroll, Hydraulic Servo-systems, 2003)"),
    ("valve_bandwidth", 30.0,
     "Hz: 30, large-signal −90° frequency of the size-10 pilot-operated class (20-50 Hz); "
     "> 3x the boom's first mode (3.9 Hz at 400 kg) and the rigid boom on the oil column "
     "(3.7-5.3 Hz over 30-60°), Moog's selection rule"),
    ("valve_damping", 0.7,
     "-: 0.7, typical of a tuned spool position loop (~5 % step overshoot)"),
    ("spool_max", _SPOOL_MAX,
     "m: 1 mm, the model's spool coordinate kept at the paper controller's limit; the main "
     "spool's physical travel (a few mm) would rescale k_q and the overlap together, same flow"),
    ("valve_deadband", _DEADBAND,
     "m: 0.1 mm = 10 % of the stroke, an overlapped spool (proportional valves with overlap "
     "10-20 %; Moog D680 spool 'D' ±10 %), no flow with the valve centred"),
    ("relief_pressure", 28.0e6,
     "Pa: 28 MPa, port (shock) reliefs set above the 25 MPa main relief so they act only on "
     "load-induced pressure peaks"),
    ("relief_gain", 1.5e-9,
     "m³/(s·Pa): 1.5e-9, ~90 L/min per MPa over cracking (a direct-acting cartridge relief "
     "passing 100 L/min at ~1 MPa override); explicit-Euler limit 4e-8 at 2 L, dt = 1e-4 s"),
    ("pump_flow", _PUMP_FLOW,
     "m³/s: 400 L/min, covers the valve's full-open flow on the luff (max 398 L/min at 90° with "
     "no payload, sizing.luff_velocity x A_bore); e.g. two 100 cm³/rev axial piston pumps at "
     "2000 min⁻¹"),
    ("supply_volume", 5.0e-3,
     "m³: 5 L, pressure line pump -> valve (e.g. 6 m of DN32 hose, 4.8 L) and valve galleries, "
     "no accumulator"),
    ("main_relief_gain", _PUMP_FLOW / 1.0e6,
     "m³/(s·Pa): 6.7e-9 = pump_flow / 1 MPa, the main relief passes the whole pump flow 1 MPa "
     "(4 %) over its 25 MPa setting (pilot-operated relief class)"),
    ("friction_coulomb", 5.0e3,
     "N: 5 kN = 1 % of the max piston force A_bore P_s = 500 kN (cylinder seal friction "
     "1-3 % of the max force)"),
    ("friction_static", 7.5e3,
     "N: 7.5 kN = 1.5 x Coulomb (breakaway of elastomer/PTFE seals 1.2-2 x the sliding force)"),
    ("stribeck_velocity", 5.0e-3,
     "m/s: 5 mm/s, seal Stribeck velocities are mm/s to cm/s (Armstrong-Hélouvry, Dupont, "
     "Canudas de Wit, Automatica 30 (1994))"),
    ("friction_viscous", 4.0e3,
     "N·s/m: 4 kN·s/m, 1.3 kN at the 0.33 m/s full-open speed"),
    ("counterbalance", True,
     "on: luffing cylinders of cranes carry a bore-side counterbalance valve (load holding and "
     "hose-burst protection, EN 13000)"),
    ("counterbalance_pressure", 5.2e6,
     "Pa: 5.2 MPa = 1.3 x 4.0 MPa, the bore pressure holding 600 kg at 15° with the rod side at "
     "tank (the 1.3x rule for reliable reseating)"),
    ("counterbalance_pilot_ratio", 3.0,
     "-: 3:1, the ratio recommended for unstable loads such as booms (e.g. Sun Hydraulics "
     "CBEA, 3:1)"),
    ("counterbalance_band", 1.0e6,
     "Pa: 1 MPa from cracked to fully open, ~20 % of the setting"),
    ("sensor_noise", 3.0,
     "-: 3: σ 3e-4 rad (0.017°, crane-grade boom angle sensor), 3 mm tip (strain-gauge or "
     "GNSS class), 0.3 MPa pressure (0.5-1 % FS of a 40 MPa transmitter)"),
    ("sensor_resolution", 4.0,
     "-: 4: a 14-bit angle encoder (2π/2^14), 0.4 mm tip, a 14-bit pressure channel "
     "(P_s/2^14 = 1.5 kPa)"),
)

PRESETS: dict[str, dict[str, Any]] = {
    "paper": {},
    "realistic": {name: value for name, value, _ in _REALISTIC},
}

PRESET_SOURCES: dict[str, dict[str, str]] = {
    "paper": {},
    "realistic": {name: source for name, _, source in _REALISTIC},
}


def _known(name: str) -> None:
    if name not in PRESETS:
        hint = suggest(str(name), PRESETS)
        raise ParamError(f"unknown preset {name!r}" + (f"; {hint}" if hint else "")
                         + f"; valid presets: {', '.join(PRESETS)}")


def preset_params(name: str, base: Params | None = None) -> Params:
    """The parameters of preset ``name``: its overrides applied to ``base`` (default: the
    defaults, i.e. Table 1). An unknown name raises :class:`ParamError` with "did you mean"."""
    _known(name)
    return (base if base is not None else Params()).replace(**PRESETS[name])


def preset_sources(name: str) -> dict[str, str]:
    """Source of every parameter under preset ``name``: the preset's own for the values it
    sets, the field's ``source`` metadata for the rest."""
    _known(name)
    out = {}
    for field_name in Params.field_names():
        _, f = Params.field_info(field_name)
        out[field_name] = PRESET_SOURCES[name].get(field_name, f.metadata["source"])
    return out
