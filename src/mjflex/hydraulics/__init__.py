"""Hydraulic actuator layer: cylinder geometry, servo-valve flows, chamber pressures, force.

Plain functions (no MuJoCo import) and one small interface, :class:`Actuator`, that a plant
drives every physics step. See ``actuator.py`` for the interface.
"""

from mjflex.hydraulics.actuator import Actuator, HydraulicCylinder
from mjflex.hydraulics.chamber import clamp_pressures, cylinder_force, joint_torque, pressure_rates
from mjflex.hydraulics.geometry import (
    CylinderGeometry,
    chamber_volumes,
    cylinder_length,
    cylinder_length_derivatives,
    hydraulic_coef,
    stroke_limits,
)
from mjflex.hydraulics.valve import orifice_factors, valve_flows

__all__ = [
    "Actuator",
    "HydraulicCylinder",
    "CylinderGeometry",
    "chamber_volumes",
    "clamp_pressures",
    "cylinder_force",
    "cylinder_length",
    "cylinder_length_derivatives",
    "hydraulic_coef",
    "joint_torque",
    "orifice_factors",
    "pressure_rates",
    "stroke_limits",
    "valve_flows",
]
