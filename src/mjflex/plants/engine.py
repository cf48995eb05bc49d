"""The physics-step loop of the MuJoCo plant: MuJoCo's mechanics with the cylinders between.

Every physics step, for each cylinder i (actuator ``act[i]``, velocity v = ẏ now)::

    F_i, D_i = cylinder_step(cyl[i], state[i], spool_i, actuator_length, v, dt)
    ctrl[act[i]] = F_i + D_i v;  biasprm[act[i], 2] = −D_i
    mj_step2(m, d); mj_step1(m, d)                      (velocities and positions, then the
                                                         kinematics the next step reads)
    E_stop,i −= (s f_i + D_i ẏ_n+1) v̄ dt               the end stop's work: its limit force f
                                                         (sensor, s = +1 at the bottom) and its
                                                         damper D, at the step's mean rate v̄

The end stops' stiffness is a MuJoCo limit constraint on each cylinder's transmission
(:mod:`mjflex.plants.stops`), solved with the step; their damper is in F_i, D_i
(:func:`~mjflex.hydraulics.stepper.rod_force`).

The actuator is affine (force = ctrl + biasprm[2]·ẏ): MuJoCo applies exactly F_i, and its
``implicitfast`` integrator takes the velocity slope −D_i (friction near stick, end-stop damping)
implicitly, which the few-kg body carrying the pin needs (explicit, dt D / m is ~1e3). With no
friction and away from the stops D = 0 and the step is the first stage's, bit for bit.

Two steppers run this loop behind one interface (``steps(n, spool) -> clamped steps``):

- :class:`PythonStepper`, the reference: the loop in Python, MuJoCo through its bindings;
- :class:`CompiledStepper`: the same loop compiled with numba and run without the GIL, calling
  ``mj_step1`` / ``mj_step2`` of the wheel's own ``libmujoco`` through their C addresses with
  ``model._address`` / ``data._address``, and reading and writing MjData only through the numpy
  views the bindings expose (``actuator_length``, ``actuator_velocity``, ``ctrl``).

No callback is installed and no struct memory is searched: nothing is global to the process, so
any number of plants with different parameters live in one process and step on several threads
at once. The compiled code holds no MuJoCo address or struct offset (the function addresses are
arguments), so numba's disk cache is independent of the MuJoCo build; :func:`library` refuses a
MuJoCo whose library or entry points it cannot find, with :class:`EngineError`.
"""

from __future__ import annotations

import ctypes
import functools
import os
import weakref
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np

from mjflex._jit import CACHE_DIR, HAVE_NUMBA, jit, parallel_call
from mjflex.errors import EngineError
from mjflex.hydraulics.chamber import cylinder_force
from mjflex.hydraulics.end_stop import end_stop_slope
from mjflex.hydraulics.stepper import FRICTION_E, P1, P2, STOP_ENERGY, cylinder_step

__all__ = ["EngineError", "StepFunctions", "MjViews", "CylinderViews", "library",
           "step_functions", "available", "address", "call_mujoco", "PythonStepper",
           "CompiledStepper", "make_stepper", "run_steps", "run_steps_batch", "step_batch",
           "book_stops", "book_step", "stop_slopes", "MECH_BOOKS", "DAMPING_E", "CONSTRAINT_E"]

MIN_MUJOCO = (3, 0)  # mj_step1/mj_step2(const mjModel*, mjData*) and ``_address`` since then
# The mechanism's books the step loop keeps per plant [J]: what the joints' dampers took, and
# what the constraints other than the end stops' limits took (the cylinders' dry friction, a
# model's own joint friction and limits).
MECH_BOOKS = ("damping_e", "constraint_e")
DAMPING_E, CONSTRAINT_E = range(len(MECH_BOOKS))


class StepFunctions(NamedTuple):
    """C entry points of MuJoCo's split step and of the kinematics a model's observation
    recomputes on a shadow MjData (:mod:`mjflex.plants.observe`), as integer addresses."""

    step1: int
    step2: int
    kinematics: int
    com_pos: int
    com_vel: int


class MjViews(NamedTuple):
    """What the physics loop reads and writes of one MuJoCo model and its data: the step's C
    addresses, MjModel's and MjData's addresses, the bindings' numpy views (they stay valid for
    the MjData's life: MuJoCo never reallocates its arena), the cylinders' actuators and dt."""

    step1: int
    step2: int
    model: int
    data: int
    length: np.ndarray  # actuator_length
    velocity: np.ndarray  # actuator_velocity
    ctrl: np.ndarray
    bias: np.ndarray  # actuator_biasprm
    sensordata: np.ndarray
    act: np.ndarray  # the cylinders' actuator ids
    dt: float
    qvel: np.ndarray
    qfrc_constraint: np.ndarray
    dof_damping: np.ndarray  # model's
    books: np.ndarray  # (MECH_BOOKS,): the mechanism's energy books since the rest [J]
    scratch: np.ndarray  # (4, cylinders): the loop's per-step values, kept between calls
    qvel_before: np.ndarray  # (nv,): the velocities at a step's start


class CylinderViews(NamedTuple):
    """The cylinders of one plant: their :data:`~mjflex.hydraulics.stepper.CYLINDER_DTYPE`
    records, their state rows (:data:`~mjflex.hydraulics.stepper.STATE_FIELDS`) and the spool
    each holds over the steps [m]."""

    cyl: np.ndarray
    state: np.ndarray
    spool: np.ndarray


def _version(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(p) for p in text.split(".")[:2])
    except ValueError:
        raise EngineError(f"cannot read the MuJoCo version {text!r}") from None


_ENTRY_POINTS = ("mj_step1", "mj_step2", "mj_kinematics", "mj_comPos", "mj_comVel")


@functools.cache
def library(version: str | None = None, folder: str | None = None) -> ctypes.CDLL:
    """The shared library of the installed MuJoCo wheel (``libmujoco.so.<version>`` beside the
    bindings), checked for ``mj_step1``/``mj_step2``; raises :class:`EngineError` otherwise."""
    version = mujoco.__version__ if version is None else version
    if _version(version) < MIN_MUJOCO:
        raise EngineError(f"MuJoCo {version} is too old for the compiled engine (needs "
                          f">= {'.'.join(map(str, MIN_MUJOCO))}); use compiled=False")
    folder = Path(os.path.dirname(mujoco.__file__) if folder is None else folder)
    names = (f"libmujoco.so.{version}", "libmujoco.so", f"libmujoco.{version}.dylib",
             "libmujoco.dylib", "mujoco.dll")
    path = next((folder / n for n in names if (folder / n).is_file()), None)
    if path is None:
        raise EngineError(f"no MuJoCo shared library for MuJoCo {version} in {folder} "
                          f"(looked for {', '.join(names)}); use compiled=False")
    lib = ctypes.CDLL(str(path))
    for name in _ENTRY_POINTS:
        if not hasattr(lib, name):
            raise EngineError(f"{path.name} has no {name}; use compiled=False")
    if not hasattr(mujoco.MjData, "_address") or not hasattr(mujoco.MjModel, "_address"):
        raise EngineError(f"MuJoCo {version}'s bindings do not expose struct addresses "
                          "(_address); use compiled=False")
    return lib


@functools.cache
def step_functions() -> StepFunctions:
    """Addresses of :data:`StepFunctions`' entry points in :func:`library`; where the compiled
    engine cannot run (no numba), small stand-ins that :func:`call_mujoco` maps to the bindings."""
    if not HAVE_NUMBA:
        return StepFunctions(*range(1, len(_ENTRY_POINTS) + 1))
    lib = library()
    return StepFunctions(*(ctypes.cast(getattr(lib, name), ctypes.c_void_p).value
                           for name in _ENTRY_POINTS))


_STRUCTS: weakref.WeakValueDictionary = weakref.WeakValueDictionary()


def address(obj: mujoco.MjModel | mujoco.MjData) -> int:
    """``obj``'s struct address for compiled code (and for :func:`call_mujoco` without numba,
    which finds the object by it)."""
    _STRUCTS[obj._address] = obj
    return int(obj._address)


def call_mujoco(fn: int, model: int, data: int) -> None:
    """Call MuJoCo's ``void fn(const mjModel*, mjData*)`` at address ``fn`` on the structs at
    ``model`` and ``data``: in compiled code a direct C call; in plain Python (``MJFLEX_NO_JIT``)
    the binding of the same function on the objects :func:`address` registered."""
    fns = step_functions()
    binding = {fns.step1: mujoco.mj_step1, fns.step2: mujoco.mj_step2,
               fns.kinematics: mujoco.mj_kinematics, fns.com_pos: mujoco.mj_comPos,
               fns.com_vel: mujoco.mj_comVel}[fn]
    binding(_STRUCTS[model], _STRUCTS[data])


def available() -> bool:
    """Whether the compiled engine can run here (numba present and enabled, MuJoCo usable)."""
    if not HAVE_NUMBA:
        return False
    try:
        library()
    except EngineError:
        return False
    return True


if HAVE_NUMBA:
    from llvmlite import ir
    from numba import types
    from numba.extending import intrinsic, overload

    @intrinsic
    def _call_c(typingctx, fn, model, data):
        """Call ``void fn(const mjModel*, mjData*)`` at integer address ``fn``."""
        def codegen(context, builder, sig, args):
            ptr = ir.IntType(8).as_pointer()
            fnty = ir.FunctionType(ir.VoidType(), [ptr, ptr])
            f = builder.inttoptr(args[0], fnty.as_pointer())
            builder.call(f, [builder.inttoptr(args[1], ptr), builder.inttoptr(args[2], ptr)])
            return context.get_dummy_value()
        return types.void(types.intp, types.intp, types.intp), codegen

    @overload(call_mujoco)
    def _call_mujoco_compiled(fn, model, data):
        return lambda fn, model, data: _call_c(fn, model, data)


@jit
def stop_slopes(cyl: np.ndarray, length: np.ndarray, velocity: np.ndarray, act: np.ndarray,
                out: np.ndarray) -> None:
    """Each cylinder's end-stop damper slope ∂F/∂ẏ <= 0 now, where its stops are constraints
    (``cyl["stop_constraint"]``; 0 elsewhere): the part of :func:`rod_damping` that is the
    stop's, into ``out``."""
    for i in range(act.size):
        c, a = cyl[i], act[i]
        out[i] = 0.0
        if c["stop_constraint"] != 0.0:
            out[i] = end_stop_slope(length[a], velocity[a], c["y_min"], c["y_max"],
                                    c["end_stop_stiffness"], c["end_stop_damping"])


@jit
def book_stops(cyl: np.ndarray, state: np.ndarray, sensordata: np.ndarray, length: np.ndarray,
               before: np.ndarray, slopes: np.ndarray, velocity: np.ndarray, act: np.ndarray,
               dt: float) -> float:
    """Add each cylinder's end-stop work of the step just taken to its ``STOP_ENERGY``, at the
    step's mean rate v̄ = (ẏ_n + ẏ_n+1)/2 (``before[i]``, ``velocity``): the limit force
    f >= 0 its sensor read (``cyl["stop_sensor"]``, -1: none), pushing into the stroke (+ at the
    bottom, − at the head), and the stop's damper ``slopes[i]`` ẏ_n+1 (the implicit step takes
    it at the new rate). With the semi-implicit step's m (v_n+1 − v_n) = dt f this is exactly
    the kinetic energy they took out (tests/test_end_stops.py). Returns the limit constraints'
    work on the mechanism over the step [J] (the part of MuJoCo's constraint force that is the
    stops')."""
    limits = 0.0
    for i in range(act.size):
        a = act[i]
        mean = 0.5 * (before[i] + velocity[a])
        work = slopes[i] * velocity[a] * mean * dt  # the damper's, <= 0 while it brakes
        adr = int(cyl[i]["stop_sensor"])
        if adr >= 0 and sensordata[adr] != 0.0:
            side = 1.0 if length[a] < 0.5 * (cyl[i]["y_min"] + cyl[i]["y_max"]) else -1.0
            limit = side * sensordata[adr] * mean * dt
            limits += limit
            work += limit
        state[i, STOP_ENERGY] -= work
    return limits


@jit
def book_step(mj: MjViews, cyl: np.ndarray, state: np.ndarray, before: np.ndarray,
              slopes: np.ndarray, applied: np.ndarray, damping: np.ndarray,
              qvel_before: np.ndarray) -> None:
    """The books of the step just taken, all at the step's mean rates v̄ (the semi-implicit
    step's m (v_n+1 − v_n) = dt f makes f v̄ dt exactly the kinetic energy f put in): the end
    stops (:func:`book_stops`); each cylinder's seal friction force (``FRICTION_E``: what the
    actuator applied, ``applied[i]`` + bias·ẏ_n+1 with the implicit ``damping[i]``, less the
    pressure force Eq. 19 and the stop's damper); the joints' dampers (``dof_damping``·q̇_n+1,
    as ``implicitfast`` applies them) and MuJoCo's constraints other than the stops' limits
    (the cylinders' dry friction), into ``mj.books``."""
    _book(cyl, state, mj.sensordata, mj.length, mj.velocity, mj.act, mj.dt, mj.qvel,
          mj.qfrc_constraint, mj.dof_damping, mj.books, before, slopes, applied, damping,
          qvel_before)


@jit
def _book(cyl, state, sensordata, length, velocity, act, dt, qvel, qfrc, dof_damping, books,
          before, slopes, applied, damping, qvel_before):
    limits = book_stops(cyl, state, sensordata, length, before, slopes, velocity, act, dt)
    for i in range(act.size):
        v = velocity[act[i]]
        force = applied[i] - damping[i] * v
        friction = (force - cylinder_force(state[i, P1], state[i, P2], cyl[i]["area_bore"],
                                           cyl[i]["area_rod"]) - slopes[i] * v)
        state[i, FRICTION_E] -= friction * 0.5 * (before[i] + v) * dt
    damped = 0.0
    constrained = 0.0
    for j in range(qvel.size):
        mean = 0.5 * (qvel_before[j] + qvel[j])
        damped += dof_damping[j] * qvel[j] * mean
        constrained += qfrc[j] * mean
    books[DAMPING_E] += damped * dt
    books[CONSTRAINT_E] -= constrained * dt - limits


@jit(nogil=True)
def run_steps(mj: MjViews, cylinders: CylinderViews, n: int) -> int:
    """``n`` physics steps of the loop in the module docstring, each cylinder ``i`` holding
    ``cylinders.spool[i]``, booked (:func:`book_step`); returns the number of cylinder steps in
    which the make-up valves (the cavitation clamp) acted."""
    cyl, state, spool, act = cylinders.cyl, cylinders.state, cylinders.spool, mj.act
    length, velocity, dt = mj.length, mj.velocity, mj.dt
    clamped = 0
    before, slopes, applied, damping = (mj.scratch[0], mj.scratch[1], mj.scratch[2],
                                        mj.scratch[3])
    qvel_before = mj.qvel_before
    sensordata, qvel, qfrc, dof_damping, books = (mj.sensordata, mj.qvel, mj.qfrc_constraint,
                                                  mj.dof_damping, mj.books)
    for _ in range(n):
        stop_slopes(cyl, length, velocity, act, slopes)
        qvel_before[:] = qvel
        for i in range(act.size):
            a = act[i]
            v = velocity[a]
            before[i] = v
            force, damp, hit = cylinder_step(cyl[i], state[i], spool[i], length[a], v, dt)
            applied[i] = force + damp * v
            damping[i] = damp
            mj.ctrl[a] = applied[i]
            mj.bias[a, 2] = -damp
            clamped += hit
        call_mujoco(mj.step2, mj.model, mj.data)
        call_mujoco(mj.step1, mj.model, mj.data)
        _book(cyl, state, sensordata, length, velocity, act, dt, qvel, qfrc, dof_damping, books,
              before, slopes, applied, damping, qvel_before)  # book_step, its views hoisted
    return clamped


if HAVE_NUMBA:
    import numba

    @numba.njit(cache=CACHE_DIR is not None, nogil=True, parallel=True, error_model="numpy")
    def run_steps_batch(mjs, cylinders, n: int, clamped: np.ndarray) -> None:
        """:func:`run_steps` for many plants at once (``mjs``, ``cylinders``: typed lists of
        their records), one plant per core (``prange``); plant ``b``'s clamped steps are added
        to ``clamped[b]``."""
        for i in numba.prange(len(mjs)):
            b = np.int64(i)  # prange counts in uint64
            clamped[b] += run_steps(mjs[b], cylinders[b], n)
else:  # pragma: no cover
    run_steps_batch = None


class PythonStepper:
    """The reference: the step loop in Python, MuJoCo through its bindings."""

    compiled = False

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, cyl: np.ndarray,
                 state: np.ndarray, act: np.ndarray) -> None:
        self.model, self.data, self.cyl, self.state, self.act = model, data, cyl, state, act
        self.dt = float(model.opt.timestep)
        self.spool = np.zeros(act.size)  # per cylinder, held over the steps
        self.books = np.zeros(len(MECH_BOOKS))
        fns = step_functions()
        d = data
        self.views = MjViews(fns.step1, fns.step2, address(model), address(d),
                             d.actuator_length, d.actuator_velocity, d.ctrl,
                             model.actuator_biasprm, d.sensordata, act, self.dt, d.qvel,
                             d.qfrc_constraint, model.dof_damping, self.books,
                             np.zeros((4, act.size)), np.zeros(model.nv))

    def steps(self, n: int, spool: np.ndarray) -> int:
        m, d, dt, mj = self.model, self.data, self.dt, self.views
        length, velocity, ctrl, bias = (d.actuator_length, d.actuator_velocity, d.ctrl,
                                        m.actuator_biasprm)
        clamped = 0
        k = self.act.size
        before, slopes, applied, damping = (np.empty(k), np.empty(k), np.empty(k),
                                            np.empty(k))
        qvel_before = np.empty(m.nv)
        for _ in range(n):
            stop_slopes(self.cyl, length, velocity, self.act, slopes)
            qvel_before[:] = d.qvel
            for i, a in enumerate(self.act):
                v = float(velocity[a])
                before[i] = v
                force, damp, hit = cylinder_step(self.cyl[i], self.state[i],
                                                 float(spool[i]), float(length[a]), v, dt)
                applied[i] = force + damp * v
                damping[i] = damp
                ctrl[a] = applied[i]
                bias[a, 2] = -damp
                clamped += int(hit)
            mujoco.mj_step2(m, d)
            mujoco.mj_step1(m, d)
            book_step(mj, self.cyl, self.state, before, slopes, applied, damping, qvel_before)
        return clamped


class CompiledStepper(PythonStepper):
    """The same loop compiled (:func:`run_steps`), without the GIL."""

    compiled = True

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, cyl: np.ndarray,
                 state: np.ndarray, act: np.ndarray) -> None:
        super().__init__(model, data, cyl, state, act)
        self.cylinders = CylinderViews(cyl, state, self.spool)

    def steps(self, n: int, spool: np.ndarray) -> int:
        if spool is not self.spool:
            self.spool[:] = spool
        return run_steps(self.views, self.cylinders, n)


def make_stepper(compiled: bool | None, model: mujoco.MjModel, data: mujoco.MjData,
                 cyl: np.ndarray, state: np.ndarray, act: np.ndarray,
                 ) -> PythonStepper | CompiledStepper:
    """The compiled stepper when ``compiled`` (``None``: when :func:`available`), else the
    reference; ``compiled=True`` where the engine cannot run raises :class:`EngineError`."""
    if compiled is None:
        compiled = available()
    if not compiled:
        return PythonStepper(model, data, cyl, state, act)
    if not HAVE_NUMBA:
        raise EngineError("the compiled engine needs numba (pip install numba, and "
                          "MJFLEX_NO_JIT unset)")
    return CompiledStepper(model, data, cyl, state, act)


class _Batch:
    """The compiled steppers of a fixed set of plants, packed once for
    :func:`run_steps_batch`."""

    def __init__(self, steppers: list[CompiledStepper]) -> None:
        from numba import typed

        self.size = len(steppers)
        self.mjs = typed.List([s.views for s in steppers])
        self.cylinders = typed.List([s.cylinders for s in steppers])
        self.clamped = np.zeros(self.size, dtype=np.int64)

    def steps(self, n: int) -> np.ndarray:
        self.clamped[:] = 0
        parallel_call(run_steps_batch, self.mjs, self.cylinders, n, self.clamped)
        return self.clamped


def step_batch(steppers: list, steps: list[int], cache: dict | None = None) -> list[int]:
    """``steps[i]`` physics steps of ``steppers[i]``, each with the spool it holds
    (``stepper.spool``); compiled ones with a common step count together on all cores
    (:func:`run_steps_batch`), the others one by one. Returns each stepper's clamped steps.
    ``cache`` (a dict the caller keeps) holds the packed batch between calls for the same set
    of steppers."""
    n = steps[0]
    compiled = ([s for s in steppers if s.compiled] if all(k == n for k in steps) else [])
    out = {}
    if len(compiled) > 1:
        key = tuple(id(s) for s in compiled)
        batch = cache.get(key) if cache is not None else None
        if batch is None:
            batch = _Batch(compiled)
            if cache is not None:
                cache.clear()
                cache[key] = batch
        for s, c in zip(compiled, batch.steps(n), strict=True):
            out[id(s)] = int(c)
    for s, k in zip(steppers, steps, strict=True):
        if id(s) not in out:
            out[id(s)] = s.steps(k, s.spool)
    return [out[id(s)] for s in steppers]
