"""One physics step of a hydraulic cylinder: the one chamber stepper every path calls.

The MuJoCo plant's plain-Python loop, its compiled tick loop (:mod:`mjflex.plants.engine`) and the
tests all step a cylinder through :func:`cylinder_step`, so the physics has one home. A cylinder is
described by one record of :data:`CYLINDER_DTYPE` (a named, structured numpy record: compiled code
reads it by field name, no positional packs) and its state by a float64 vector indexed by
:data:`STATE_FIELDS`.

One step over dt, given the mechanics' current actuator length y and rate ẏ::

    x_v ← spool_step(x_v, command)          valve dynamics and travel limit (hydraulics.spool)
    x_e = x_v outside the overlap, else 0    deadband (hydraulics.spool.effective_opening)
    Q1, Q2 = valve_flows(P, x_e, P_s)        Eqs. 14-15 (corrected branches), P_s the supply's
    port reliefs, counterbalance on the bore's outflow (hydraulics.relief.port_flows)
    (Ṗ1, Ṗ2) = pressure_rates(P, Q, y, ẏ)    Eqs. 16-18, volumes at y held within the stroke
    P ← P + dt Ṗ, then the cavitation clamp P ≥ P_r     (ERRATA: the paper has no clamp)
    P_s ← P_s + dt Ṗ_s                        pump into the supply volume, main relief
    F = P1 A_bore − P2 A_rod                 Eq. 19
        + friction(ẏ) + end_stop(y, ẏ)       Stribeck seal friction, stroke-end stops

The paper preset (ideal valve, no overlap, no relief, ideal supply, no friction) reduces each line
to the first stage's model exactly (the added terms are exact zeros), and the stops act only
beyond the stroke. Called after the mechanics stepped (semi-implicit pair, see
:mod:`mjflex.plants.mujoco_plant`).
"""

from __future__ import annotations

import numpy as np

from mjflex._jit import jit
from mjflex.hydraulics.chamber import clamp_pressures, cylinder_force, pressure_rates
from mjflex.hydraulics.end_stop import end_stop_force, end_stop_slope
from mjflex.hydraulics.friction import stribeck_friction, stribeck_friction_slope
from mjflex.hydraulics.geometry import CylinderGeometry, chamber_volumes
from mjflex.hydraulics.relief import (
    counterbalance_factor,
    port_flows,
    supply_flow,
    supply_pressure_rate,
)
from mjflex.hydraulics.spool import effective_opening, spool_step, valve_model_code
from mjflex.hydraulics.valve import orifice_factors, valve_flows
from mjflex.params import HydraulicParams

__all__ = ["CYLINDER_DTYPE", "STATE_FIELDS", "P1", "P2", "SPOOL", "SPOOL_RATE", "SUPPLY",
           "ENERGY", "STOP_TIME", "STOP_ENERGY", "cylinder_record", "cylinder_step",
           "chamber_rates", "rod_force", "rod_damping", "rest_state"]

# Every constant a compiled core needs about one cylinder, by name (SI units).
CYLINDER_DTYPE = np.dtype([
    ("area_bore", "f8"), ("area_rod", "f8"),            # m²
    ("flow_gain", "f8"),                                # m²/(s·√Pa), k_q of Eq. 14
    ("supply_pressure", "f8"), ("tank_pressure", "f8"),  # Pa (supply: main relief setting)
    ("leakage", "f8"),                                  # m⁵/(N·s), C_im
    ("beta_e", "f8"),                                   # Pa
    ("y_min", "f8"), ("y_max", "f8"),                   # m, stroke
    ("dead_volume", "f8"),                              # m³
    ("clamp", "f8"),                                    # 1 = cavitation clamp on
    ("l0", "f8"), ("l1", "f8"), ("alpha", "f8"),        # m, m, rad: mounting (Eq. 8)
    ("valve_model", "f8"),                              # 0 ideal, 1 first, 2 second order
    ("valve_bandwidth", "f8"), ("valve_damping", "f8"),  # Hz, -
    ("spool_max", "f8"), ("valve_deadband", "f8"),      # m, m
    ("relief_pressure", "f8"), ("relief_gain", "f8"),   # Pa (0 = none), m³/(s·Pa)
    ("pump_flow", "f8"), ("supply_volume", "f8"),       # m³/s (0 = ideal supply), m³
    ("main_relief_gain", "f8"),                         # m³/(s·Pa)
    ("friction_coulomb", "f8"), ("friction_static", "f8"),  # N, N
    ("stribeck_velocity", "f8"), ("friction_viscous", "f8"),  # m/s, N·s/m
    ("friction_smoothing", "f8"),                       # m/s
    ("end_stop_stiffness", "f8"), ("end_stop_damping", "f8"),  # N/m (0 = off), N·s/m
    ("stop_constraint", "f8"),                          # 1: the stops are MuJoCo limit
    # constraints (mjflex.plants.stops, the MuJoCo plants), not part of rod_force
    ("stop_sensor", "f8"),                              # sensordata address of the stop's
    # limit force, -1: none
    ("counterbalance", "f8"),                           # 1 = bore-side counterbalance valve
    ("counterbalance_pressure", "f8"), ("counterbalance_pilot_ratio", "f8"),
    ("counterbalance_band", "f8"),                      # Pa, -, Pa
])

# The cylinder's own state, in this order: chamber pressures [Pa], spool position [m] and rate
# [m/s], supply pressure [Pa], energy the supply delivered [J], time on an end stop [s], energy
# the end stops absorbed [J] (the work of the mechanism on them; negative while they give back
# what their compliance stored).
STATE_FIELDS = ("p1", "p2", "spool", "spool_rate", "supply", "energy", "stop_time",
                "stop_energy")
P1, P2, SPOOL, SPOOL_RATE, SUPPLY, ENERGY, STOP_TIME, STOP_ENERGY = range(len(STATE_FIELDS))

_FROM_PARAMS = ("area_bore", "area_rod", "flow_gain", "supply_pressure", "tank_pressure",
                "leakage", "beta_e", "dead_volume", "valve_bandwidth", "valve_damping",
                "spool_max", "valve_deadband", "relief_pressure", "relief_gain", "pump_flow",
                "supply_volume", "main_relief_gain", "friction_coulomb", "friction_static",
                "stribeck_velocity", "friction_viscous", "friction_smoothing",
                "end_stop_stiffness", "end_stop_damping", "counterbalance_pressure",
                "counterbalance_pilot_ratio", "counterbalance_band")


def cylinder_record(hyd: HydraulicParams, geometry: CylinderGeometry) -> np.void:
    """The :data:`CYLINDER_DTYPE` record of one cylinder."""
    rec = np.zeros((), CYLINDER_DTYPE)
    for name in _FROM_PARAMS:
        rec[name] = getattr(hyd, name)
    rec["clamp"] = 1.0 if hyd.pressure_clamp else 0.0
    rec["counterbalance"] = 1.0 if hyd.counterbalance else 0.0
    rec["valve_model"] = valve_model_code(hyd.valve_model)
    for name in ("y_min", "y_max", "l0", "l1", "alpha"):
        rec[name] = getattr(geometry, name)
    rec["stop_constraint"] = 0.0
    rec["stop_sensor"] = -1.0
    return rec[()]


def rest_state(c, force: float) -> tuple[np.ndarray, float]:
    """The state that holds ``force`` [N] at rest, and the spool command that keeps it there.

    With the piston at rest the only pressure equilibrium with a steady spool is the valve's
    leakage-balanced null: the spool lets in exactly the leakage C_im (P1 − P2), which for either
    spool sign gives P1 + P2 = P_s + P_r; with Eq. 19 this fixes P1 = (F + (P_s + P_r) A_rod) /
    (A_bore + A_rod). The opening x_e = C_im (P1 − P2) / (k_q g1) is tiny (µm) but makes the state
    a true equilibrium of Eqs. 14-18; an overlapped spool sits a deadband further out. With a pump
    the supply rests where the main relief passes what the valve does not take,
    P_s = P_set + (Q_pump − Q_leak) / G_main. Friction is 0 at rest, the reliefs and the
    counterbalance valve are closed (its check valve passes the inflow). Raises ValueError when
    the supply cannot hold the force.
    """
    pr, a1, a2 = c["tank_pressure"], c["area_bore"], c["area_rod"]
    ps = c["supply_pressure"]
    leak = 0.0
    for _ in range(3 if c["pump_flow"] > 0.0 else 1):  # supply and leakage settle together
        if c["pump_flow"] > 0.0:
            ps = c["supply_pressure"] + (c["pump_flow"] - abs(leak)) / c["main_relief_gain"]
        p1 = (force + (ps + pr) * a2) / (a1 + a2)
        p2 = ps + pr - p1
        leak = c["leakage"] * (p1 - p2)
    spool = 0.0
    if leak != 0.0:
        sign = 1.0 if leak > 0.0 else -1.0
        g1, _ = orifice_factors(p1, p2, sign, ps, pr)
        if g1 <= 0.0:
            raise ValueError(
                f"cannot hold force {force:g} N: chamber pressures ({p1:g}, {p2:g}) Pa leave the "
                f"valve no pressure drop (supply {ps:g} Pa)")
        spool = sign * (abs(leak) / (c["flow_gain"] * g1) + c["valve_deadband"])
        if abs(spool) > c["spool_max"]:
            raise ValueError(f"cannot hold force {force:g} N: the valve would have to open "
                             f"{abs(spool):g} m, beyond spool_max {c['spool_max']:g} m")
    state = np.zeros(len(STATE_FIELDS))
    state[P1], state[P2], state[SPOOL], state[SUPPLY] = p1, p2, spool, ps
    return state, spool


@jit
def chamber_rates(c, p1: float, p2: float, opening: float, ps: float, y: float,
                  y_dot: float) -> tuple[float, float, float]:
    """``(Ṗ1, Ṗ2, Q_s)``: the chamber pressure rates [Pa/s] (Eqs. 14-18 with the port reliefs
    and the counterbalance valve) and the flow the valve draws from the supply [m³/s], for the
    effective spool ``opening`` [m] and the supply at ``ps`` [Pa]. The volumes are those at y
    held within the stroke (the piston cannot pass its stops: their compliance is the
    structure's). Both plants' hydraulics go through here."""
    pr = c["tank_pressure"]
    q1, q2 = valve_flows(p1, p2, opening, c["flow_gain"], ps, pr)
    hold = 1.0
    if c["counterbalance"] != 0.0:
        hold = counterbalance_factor(p1, p2, c["counterbalance_pressure"],
                                     c["counterbalance_pilot_ratio"], c["counterbalance_band"], pr)
    q1n, q2n, _, _ = port_flows(q1, q2, p1, p2, c["relief_pressure"], c["relief_gain"], hold)
    y_in = min(max(y, c["y_min"]), c["y_max"])
    v1, v2 = chamber_volumes(y_in, c["area_bore"], c["area_rod"], c["y_min"], c["y_max"],
                             c["dead_volume"])
    dp1, dp2 = pressure_rates(p1, p2, q1n, q2n, y_dot, v1, v2, c["area_bore"], c["area_rod"],
                              c["leakage"], c["beta_e"], pr, c["clamp"] != 0.0)
    return dp1, dp2, supply_flow(q1, q2, opening)


@jit
def rod_force(c, p1: float, p2: float, y: float, y_dot: float) -> float:
    """Force along the cylinder [N], + extending: Eq. 19 plus the seal friction (Stribeck) and
    the end stops (where they are MuJoCo limit constraints, ``stop_constraint``, only their
    damper: the constraint holds their stiffness)."""
    if c["stop_constraint"] == 0.0:
        stop = end_stop_force(y, y_dot, c["y_min"], c["y_max"], c["end_stop_stiffness"],
                              c["end_stop_damping"])
    else:  # the constraint holds the stop's stiffness; its damper acts here, implicitly
        stop = end_stop_slope(y, y_dot, c["y_min"], c["y_max"], c["end_stop_stiffness"],
                              c["end_stop_damping"]) * y_dot
    friction = stribeck_friction(y_dot, c["friction_coulomb"], c["friction_static"],
                                 c["stribeck_velocity"], c["friction_viscous"],
                                 c["friction_smoothing"])
    return cylinder_force(p1, p2, c["area_bore"], c["area_rod"]) + friction + stop


@jit
def rod_damping(c, y: float, y_dot: float) -> float:
    """D = −min(∂F/∂ẏ, 0) >= 0 [N·s/m] of :func:`rod_force`: the friction's and the end stop's
    velocity slope. On the MuJoCo chain the pin sits on a body of a few kg, so these slopes
    (up to F_s/v_ε ≈ 4e7 N·s/m) are integrated implicitly (:mod:`mjflex.plants.engine`): explicit
    steps of them are unstable at any usable timestep."""
    slope = stribeck_friction_slope(y_dot, c["friction_coulomb"], c["friction_static"],
                                    c["stribeck_velocity"], c["friction_viscous"],
                                    c["friction_smoothing"])
    slope += end_stop_slope(y, y_dot, c["y_min"], c["y_max"], c["end_stop_stiffness"],
                            c["end_stop_damping"])
    return -slope if slope < 0.0 else 0.0


@jit
def cylinder_step(c, state: np.ndarray, command: float, y: float, y_dot: float,
                  dt: float) -> tuple[float, float, bool]:
    """Advance ``state`` in place by one step of ``dt`` [s] with the spool commanded to
    ``command`` [m] and the actuator at length ``y`` [m], rate ``y_dot`` [m/s] (the loop in the
    module docstring); return the force F [N] along the cylinder after the step
    (:func:`rod_force`), its velocity damping D (:func:`rod_damping`) and whether the
    cavitation clamp acted.

    ``c`` is a :data:`CYLINDER_DTYPE` record.
    """
    x, v = spool_step(int(c["valve_model"]), state[SPOOL], state[SPOOL_RATE], command, dt,
                      c["valve_bandwidth"], c["valve_damping"], c["spool_max"])
    state[SPOOL] = x
    state[SPOOL_RATE] = v
    opening = effective_opening(x, c["valve_deadband"])
    p1, p2 = state[P1], state[P2]
    pr = c["tank_pressure"]
    pump = c["pump_flow"] > 0.0
    ps = state[SUPPLY] if pump else c["supply_pressure"]
    dp1, dp2, q_supply = chamber_rates(c, p1, p2, opening, ps, y, y_dot)
    state[ENERGY] += ps * q_supply * dt
    if pump:
        dps = supply_pressure_rate(ps, c["pump_flow"], q_supply, c["supply_pressure"],
                                   c["main_relief_gain"], c["supply_volume"], c["beta_e"])
        state[SUPPLY] = max(ps + dt * dps, pr)
    p1 = p1 + dt * dp1
    p2 = p2 + dt * dp2
    clamped = False
    if c["clamp"] != 0.0:
        p1, p2, clamped = clamp_pressures(p1, p2, pr)
    state[P1] = p1
    state[P2] = p2
    if y < c["y_min"] or y > c["y_max"]:
        state[STOP_TIME] += dt
    return rod_force(c, p1, p2, y, y_dot), rod_damping(c, y, y_dot), clamped
