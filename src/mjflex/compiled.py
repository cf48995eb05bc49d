"""The chamber model as MuJoCo ``user`` actuator callbacks, compiled with numba.

With these installed, MuJoCo itself integrates the pressures (``act``, actdim = 2) and steps
``nstep`` physics steps between control ticks in C. The callbacks call the *same* functions as
the plain-Python plant (:mod:`mjflex.hydraulics`, compiled by ``mjflex._jit``), in the same order:

- ``act_dyn``: (Ṗ1, Ṗ2) from the valve flows, chamber volumes and pressure rates (Eqs. 14-18)
  at the current y = actuator length and ẏ = actuator velocity, written to ``act_dot``;
- ``act_gain``: 0;
- ``act_bias``: the force F(P + dt Ṗ) (Eq. 19) of the *next* pressures, clamped at tank pressure
  like the Python step (``actearly``), so the mechanics see the same force as in the Python
  path; MuJoCo's Euler then sets act = clamp(act + dt act_dot) with ``actrange`` (the clamp).
  Each clamped step adds one to ``userdata[0]`` (cavitation time).

Actuator parameters travel in the model: ``dynprm`` = (β_e, k_q, P_s, P_r, C_im, A_bore, A_rod,
y_min, y_max, V_dead), ``gainprm[0]`` = clamp on/off, ``biasprm[0]`` = dt. The callbacks find
mjModel/mjData arrays through the pointer fields of the C structs; their byte offsets are
located once per process by searching each struct for the address numpy reports for the field.
"""

from __future__ import annotations

import ctypes

import mujoco
import numpy as np

from mjflex._jit import HAVE_NUMBA
from mjflex.hydraulics.chamber import clamp_pressures, cylinder_force, pressure_rates
from mjflex.hydraulics.geometry import chamber_volumes
from mjflex.hydraulics.valve import valve_flows

__all__ = ["available", "install"]

_MODEL_FIELDS = ("actuator_dynprm", "actuator_gainprm", "actuator_biasprm", "actuator_actadr")
_DATA_FIELDS = ("act", "act_dot", "ctrl", "actuator_length", "actuator_velocity", "userdata")
_active = None  # (layout, callbacks) in use in this process


def available() -> bool:
    """Whether the compiled path can be used (numba installed and not disabled)."""
    return HAVE_NUMBA


def _find_offset(struct_address: int, target: int, limit_words: int = 1 << 20) -> int:
    """Byte offset of the pointer field holding ``target`` in the struct at ``struct_address``.

    Reads the struct 512 words at a time and stops at the first match: at most 511 words past
    the field it looks for, which for mjModel/mjData still lies inside their allocations (the
    pointer fields are followed by the struct's remaining fields and its arena).
    """
    chunk = 512
    for start in range(0, limit_words, chunk):
        words = np.ctypeslib.as_array(
            (ctypes.c_uint64 * chunk).from_address(struct_address + 8 * start))
        hit = np.flatnonzero(words == target)
        if hit.size:
            return 8 * (start + int(hit[0]))
    raise RuntimeError("pointer field not found in the MuJoCo struct")


def _locate(model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, int]:
    out = {}
    for name in _MODEL_FIELDS:
        out[name] = _find_offset(model._address, getattr(model, name).ctypes.data)
    for name in _DATA_FIELDS:
        out[name] = _find_offset(data._address, getattr(data, name).ctypes.data)
    return out


def _probe_offsets() -> dict[str, int]:
    """Offsets in the default hydraulic chain (every mjflex model has its structure)."""
    from mjflex.mjcf import load_model
    from mjflex.params import Params

    model, _ = load_model(Params(), "hydraulic")
    return _locate(model, mujoco.MjData(model))


if HAVE_NUMBA:
    import numba
    from numba import types
    from numba.extending import intrinsic

    # Offsets of this MuJoCo build, frozen into the compiled (and disk-cached) callbacks; the
    # cached copy reports the offsets it was built with, checked at install.
    _OFF = _probe_offsets()
    O_DYN, O_GAIN, O_BIAS = _OFF["actuator_dynprm"], _OFF["actuator_gainprm"], \
        _OFF["actuator_biasprm"]
    O_ADR, O_ACT, O_DOT = _OFF["actuator_actadr"], _OFF["act"], _OFF["act_dot"]
    O_CTRL, O_LEN, O_VEL = _OFF["ctrl"], _OFF["actuator_length"], _OFF["actuator_velocity"]
    O_USER = _OFF["userdata"]
    _SIG = types.float64(types.voidptr, types.voidptr, types.intc)

    @intrinsic
    def _f64(typingctx, addr):
        def codegen(context, builder, sig, args):
            return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.float64)))
        return types.CPointer(types.float64)(addr), codegen

    @intrinsic
    def _i32(typingctx, addr):
        def codegen(context, builder, sig, args):
            return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.int32)))
        return types.CPointer(types.int32)(addr), codegen

    @numba.njit(cache=True)
    def _word(ptr, offset):
        return numba.carray(ptr, (offset // 8 + 1,), np.uint64)[offset // 8]

    @numba.njit(cache=True)
    def _baked_offsets():
        return (O_DYN, O_GAIN, O_BIAS, O_ADR, O_ACT, O_DOT, O_CTRL, O_LEN, O_VEL, O_USER)

    @numba.njit(cache=True)
    def _rates(m_ptr, d_ptr, i):
        dyn = numba.carray(_f64(_word(m_ptr, O_DYN)), (10 * (i + 1),))
        gain = numba.carray(_f64(_word(m_ptr, O_GAIN)), (10 * (i + 1),))
        adr = numba.carray(_i32(_word(m_ptr, O_ADR)), (i + 1,))[i]
        act = numba.carray(_f64(_word(d_ptr, O_ACT)), (adr + 2,))
        ctrl = numba.carray(_f64(_word(d_ptr, O_CTRL)), (i + 1,))
        length = numba.carray(_f64(_word(d_ptr, O_LEN)), (i + 1,))
        vel = numba.carray(_f64(_word(d_ptr, O_VEL)), (i + 1,))
        b = 10 * i
        beta, kq, ps, pr, leak = dyn[b], dyn[b + 1], dyn[b + 2], dyn[b + 3], dyn[b + 4]
        a1, a2, y_min, y_max, v_dead = dyn[b + 5], dyn[b + 6], dyn[b + 7], dyn[b + 8], dyn[b + 9]
        p1, p2 = act[adr], act[adr + 1]
        q1, q2 = valve_flows(p1, p2, ctrl[i], kq, ps, pr)
        v1, v2 = chamber_volumes(length[i], a1, a2, y_min, y_max, v_dead)
        dp1, dp2 = pressure_rates(p1, p2, q1, q2, vel[i], v1, v2, a1, a2, leak, beta, pr,
                                  gain[b] != 0.0)
        return adr, dp1, dp2

    @numba.cfunc(_SIG, cache=True)
    def _act_dyn(m_ptr, d_ptr, i):
        adr, dp1, dp2 = _rates(m_ptr, d_ptr, i)
        dot = numba.carray(_f64(_word(d_ptr, O_DOT)), (adr + 2,))
        dot[adr] = dp1
        dot[adr + 1] = dp2
        return 0.0

    @numba.cfunc(_SIG, cache=True)
    def _act_gain(m_ptr, d_ptr, i):
        return 0.0

    @numba.cfunc(_SIG, cache=True)
    def _act_bias(m_ptr, d_ptr, i):
        dyn = numba.carray(_f64(_word(m_ptr, O_DYN)), (10 * (i + 1),))
        gain = numba.carray(_f64(_word(m_ptr, O_GAIN)), (10 * (i + 1),))
        bias = numba.carray(_f64(_word(m_ptr, O_BIAS)), (10 * (i + 1),))
        adr = numba.carray(_i32(_word(m_ptr, O_ADR)), (i + 1,))[i]
        act = numba.carray(_f64(_word(d_ptr, O_ACT)), (adr + 2,))
        dot = numba.carray(_f64(_word(d_ptr, O_DOT)), (adr + 2,))
        b = 10 * i
        dt = bias[b]
        p1 = act[adr] + dt * dot[adr]
        p2 = act[adr + 1] + dt * dot[adr + 1]
        if gain[b] != 0.0:
            p1, p2, clamped = clamp_pressures(p1, p2, dyn[b + 3])
            if clamped:
                user = numba.carray(_f64(_word(d_ptr, O_USER)), (1,))
                user[0] += 1.0
        return cylinder_force(p1, p2, dyn[b + 5], dyn[b + 6])


def install(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Install the compiled chamber model as MuJoCo's (process-global) user actuator callbacks.

    They act only on actuators with user dynamics/gain/bias, so force-actuated models in the
    same process are unaffected. Raises RuntimeError without numba, or when the struct layout
    of this model, or the one the cached callbacks were compiled for, differs from the probe's
    (every mjflex chain has the probe's structure).
    """
    global _active
    if not available():
        raise RuntimeError("the compiled plant needs numba (pip install numba)")
    found = _locate(model, data)
    key = tuple(found[n] for n in _MODEL_FIELDS + _DATA_FIELDS)
    if _active is not None and _active[0] != key:
        raise RuntimeError("a hydraulic model with another struct layout is already installed "
                           "in this process")
    if _active is None:
        if found != _OFF or _baked_offsets() != key:
            raise RuntimeError(
                "this model's MuJoCo struct layout differs from the one the compiled callbacks "
                "were built for (a cached build for another MuJoCo? delete the *.nbi/*.nbc files "
                "in mjflex's __pycache__); use MujocoPlant(params, compiled=False)")
        _active = (key, (_act_dyn, _act_gain, _act_bias))
    dyn, gain, bias = _active[1]
    mujoco.set_mjcb_act_dyn(dyn.ctypes)
    mujoco.set_mjcb_act_gain(gain.ctypes)
    mujoco.set_mjcb_act_bias(bias.ctypes)
