"""The valve as a controller believes it (``--controller pid``): which opening passes which
piston speed against which load, on the belief's valve (its flow gain, lands, overlap,
compensator and counterbalance valve), and how long the valve lags (docs/pid.md). Pure
functions of belief values and measured pressures (Eqs. 14-19 at steady flow)."""

from __future__ import annotations

import math

from mjflex._jit import jit
from mjflex.hydraulics.relief import counterbalance_factor
from mjflex.hydraulics.sizing import luff_velocity
from mjflex.params import HydraulicParams

__all__ = ["spool_for_speed", "meter_in_opening", "max_piston_speed", "valve_lag"]


@jit
def meter_in_opening(velocity: float, p1: float, p2: float, area_bore: float, area_rod: float,
                     flow_gain: float, supply_pressure: float, tank_pressure: float,
                     leakage: float, spool_max: float, compensated: float,
                     compensator_dp: float) -> float:
    """Spool opening beyond the overlap [m] whose meter-in land passes the piston ``velocity``
    [m/s] (+ extending) into the chamber it fills at that chamber's measured pressure
    (Eq. 14 solved for x): x = A_in v' / (k_q √Δp_in(P_in)); ±``spool_max`` where it cannot.

    v' = v + C_im (P1 − P2) (A_bore + A_rod) / (A_bore² + A_rod²) is the velocity that also
    passes the internal leakage C_im (P1 − P2) at both chambers in the least-squares sense
    (continuous through the null). P_in, A_in are P1, A_bore extending and P2, A_rod
    retracting; Δp_in = P_s − P_in, at most the compensator's Δp_c on a compensated section
    (``compensated`` 1), and at least min(5 % of P_s, Δp_in(P_r)), which keeps x finite at a
    chamber near supply. The meter-out land and a counterbalance valve set the other
    chamber's pressure, which the next tick measures: the flow linearisation of a valve
    (Jelali & Kroll 2003, Ch. 7), so the valve passes the asked flow whatever the load. The
    numbers-only form, for compiled laws; :func:`spool_for_speed` on a belief."""
    a1, a2 = area_bore, area_rod
    v = velocity + leakage * (p1 - p2) * (a1 + a2) / (a1 * a1 + a2 * a2)
    if v >= 0.0:
        p_in, area = p1, a1
    else:
        p_in, area = p2, a2
    drop = max(supply_pressure - p_in, 0.0)
    floor = max(supply_pressure - tank_pressure, 0.0)
    if compensated != 0.0:
        drop = min(drop, compensator_dp)
        floor = min(floor, compensator_dp)
    drop = max(drop, min(0.05 * supply_pressure, floor))
    s = flow_gain * math.sqrt(drop) / area
    if s <= 0.0:
        return math.copysign(spool_max, v)
    return max(-spool_max, min(spool_max, v / s))


def _meter_in_drop(p_in: float, hyd: HydraulicParams) -> float:
    """The meter-in land's pressure drop [Pa] into a chamber at ``p_in``: P_s − P_in, or
    min(P_s − P_in, Δp_c) behind a section compensator (``valve_compensated``)."""
    drop = max(hyd.supply_pressure - p_in, 0.0)
    return min(drop, hyd.compensator_dp) if hyd.valve_compensated else drop


def _lowering_rod_pressure(force: float, hyd: HydraulicParams) -> float:
    """The rod-side pressure P2 [Pa] of steady lowering through the bore's counterbalance
    valve against the weight's push ``force`` [N] (+ along the extension).

    Per metre of opening x the rod side takes A_rod v = k_q x √Δp_in(P2) (the meter-in land)
    and the bore gives A_bore v = c k_q r x √(P1 − P_r) (the meter-out land, ``meter_out_ratio``
    r, throttled by the counterbalance valve's opening
    c = clip(((P1 − P_r) + ρ (P2 − P_r) − P_cb) / band, 0, 1),
    :func:`~mjflex.hydraulics.relief.counterbalance_factor`), with P1 A_bore − P2 A_rod = F:
    x drops out, and A_rod c r √(P1 − P_r) = A_bore √Δp_in(P2) fixes P2 (bisection: the left
    side grows with P2, the right falls)."""
    a1, a2, pr = hyd.area_bore, hyd.area_rod, hyd.tank_pressure

    def residual(p2: float) -> float:
        p1 = max((force + p2 * a2) / a1, pr)
        c = counterbalance_factor(p1, p2, hyd.counterbalance_pressure,
                                  hyd.counterbalance_pilot_ratio, hyd.counterbalance_band, pr)
        return (a2 * c * hyd.meter_out_ratio * math.sqrt(p1 - pr)
                - a1 * math.sqrt(_meter_in_drop(p2, hyd)))

    lo, hi = pr, hyd.supply_pressure
    for _ in range(60):  # 2^-60 of the supply: far below any sensor's resolution
        mid = 0.5 * (lo + hi)
        if residual(mid) < 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _speed_per_opening(force: float, extend: bool, hyd: HydraulicParams) -> float:
    """|piston speed| [m/s] per metre of opening beyond the overlap at steady flow against
    ``force`` [N] (+ resisting extension), the belief's valve; 0 where it stalls.

    - Lowering through a bore-side counterbalance valve: the meter-in land feeds the rod side
      at the pressure P2 the valve's balance sets (:func:`_lowering_rod_pressure`):
      |v| / x = k_q √Δp_in(P2) / A_rod.
    - A pressure-compensated section (``valve_compensated``) otherwise: its meter-in land
      sees Δp_c whatever the load, |v| / x = k_q √Δp_c / A_in (A_in = A_bore extending,
      A_rod retracting), while the supply has Δp_c over the load (else as below).
    - Otherwise both lands at steady flow, the meter-out land ``meter_out_ratio`` x wider
      (:func:`~mjflex.hydraulics.sizing.luff_velocity` with the opening gain k_q · 1 m: the
      speed is linear in the opening).
    """
    if not extend and hyd.counterbalance:
        p2 = _lowering_rod_pressure(force, hyd)
        return hyd.flow_gain * math.sqrt(_meter_in_drop(p2, hyd)) / hyd.area_rod
    open_centre = abs(luff_velocity(force, hyd.flow_gain, hyd.supply_pressure,
                                    hyd.tank_pressure, hyd.area_bore, hyd.area_rod, extend,
                                    hyd.meter_out_ratio))
    if hyd.valve_compensated:
        area = hyd.area_bore if extend else hyd.area_rod
        return min(hyd.flow_gain * math.sqrt(hyd.compensator_dp) / area, open_centre)
    return open_centre


def spool_for_speed(velocity: float, force: float, p1: float, p2: float,
                    hyd: HydraulicParams, measured: bool = False) -> float:
    """Spool opening beyond the overlap [m] that drives the piston at ``velocity`` [m/s]
    (+ extending) by the belief ``hyd``; ±x_max where the valve cannot.

    With v' = v + C_im (P1 − P2) (A_bore + A_rod) / (A_bore² + A_rod²), the velocity that
    passes the believed internal leakage C_im (P1 − P2) at both chambers in the least-squares
    sense (continuous through the null, as :func:`~mjflex.controllers.crane.spool_for_velocity`):

    - ``measured`` False: at steady flow against ``force`` [N], x = v' / s(F), s the speed per
      opening (:func:`_speed_per_opening`);
    - ``measured`` True: the meter-in land's orifice equation at the measured pressure of the
      chamber it fills, x = A_in v' / (k_q √Δp_in(P_in)) (P_in = P1, A_in = A_bore extending;
      P2, A_rod retracting; Δp_in at least min(5 % of P_s, Δp_in(P_r))): the flow
      linearisation of a valve (Jelali & Kroll 2003, Ch. 7), so the valve passes the asked
      flow whatever the load.
    """
    if measured:
        return meter_in_opening(velocity, p1, p2, hyd.area_bore, hyd.area_rod, hyd.flow_gain,
                                hyd.supply_pressure, hyd.tank_pressure, hyd.leakage,
                                hyd.spool_max, float(hyd.valve_compensated), hyd.compensator_dp)
    a1, a2 = hyd.area_bore, hyd.area_rod
    v = velocity + hyd.leakage * (p1 - p2) * (a1 + a2) / (a1 * a1 + a2 * a2)
    s = _speed_per_opening(force, v >= 0.0, hyd)
    if s <= 0.0:
        return math.copysign(hyd.spool_max, v)
    return max(-hyd.spool_max, min(hyd.spool_max, v / s))


def max_piston_speed(force: float, extend: bool, hyd: HydraulicParams) -> float:
    """The valve's rated piston speed [m/s, > 0 or 0]: fully open (x_max − d beyond the
    overlap) against ``force`` [N], capped by the pump's largest delivery over the inflow
    area (``pump_flow`` for a fixed pump, ``pump_max_flow`` for a variable one; 0: none)."""
    v = (hyd.spool_max - hyd.valve_deadband) * _speed_per_opening(force, extend, hyd)
    pump = hyd.pump_flow if hyd.pump_model == "fixed" else hyd.pump_max_flow
    if pump > 0.0:
        v = min(v, pump / (hyd.area_bore if extend else hyd.area_rod))
    return v


def valve_lag(hyd: HydraulicParams) -> float:
    """The believed valve's lag [s] at low frequency: 1 / (2π f_v) for a first-order spool,
    2 ζ_v / (2π f_v) for a second-order one (its phase lag over ω at ω → 0), 0 for an ideal
    one."""
    if hyd.valve_model == "first_order":
        return 1.0 / (2.0 * math.pi * hyd.valve_bandwidth)
    if hyd.valve_model == "second_order":
        return 2.0 * hyd.valve_damping / (2.0 * math.pi * hyd.valve_bandwidth)
    return 0.0
