"""MJCF generator: the boom as a midpoint-hinge (Hencky) chain, tuned to beam theory.

The boom of length l is cut into N rigid segments of length h = l / N joined by elastic hinges at
x_i = (i − ½) h, i = 1..N (half segments at both ends). Hinge i has stiffness s_i · EI / h, the
per-hinge scales of :func:`mjflex.chain_tuning.hinge_distribution` for the chain's N (one set for
every payload, so a payload changed mid-run leaves the chain tuned): for 6 <= N <= 40 fitted so
the clamped-free modes 1-3, the hinged-free modes 1-3 and the static sag at 30 deg match the beam
over 0-600 kg (at N = 10: modes within 0.07 / 0.2 / 0.2 %, sag within 0.14 %); for N > 40 the
Euler-Maclaurin root correction alone; for N < 6 one scale s for every hinge, chosen so the
chain's first mode, root clamped and the payload on, matches the exact clamped-free frequency
(:func:`mjflex.beam.exact_frequency`) at the tuning payload (400 kg, the paper's nominal).
Structural damping is stiffness-proportional, c_i = b k_i, with b set by the damping ratio ζ2 at
the chain's second mode: b = 2 ζ2 / ω2 (so ζ_n = ζ2 ω_n / ω2).

MJCF names (the plant, tests and tools rely on them): root hinge ``theta``; elastic hinges
``flex_1`` .. ``flex_N`` root to tip; payload body ``payload``; cylinder sites ``cyl_base`` and
``cyl_pin``; the cylinder tendon and its actuator both ``cylinder``. Motion in the x-z plane,
gravity along −z, hinge axes −y so a positive angle lifts the boom; angles are 0 with the boom
straight and horizontal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from mjflex.beam import exact_frequency, mode_shape
from mjflex.params import BoomParams, Params
from mjflex.table1 import NOMINAL_PAYLOAD

__all__ = [
    "TUNING_PAYLOAD",
    "ChainLayout",
    "ChainModes",
    "ChainTuning",
    "chain_layout",
    "chain_modes",
    "tune_chain",
    "model_xml",
    "load_model",
    "mode_shape_mac",
]

TUNING_PAYLOAD = NOMINAL_PAYLOAD  # kg: the uniform stiffness scale is tuned here once

_HDR = "<!-- {} -->"


@dataclass(frozen=True)
class ChainLayout:
    """Where the chain's hinges and bodies sit along the undeformed boom [m]."""

    links: int
    h: float
    hinge_x: np.ndarray  # (N,) hinge positions (i − ½) h
    length: float

    def body_of(self, x: float) -> int:
        """Index of the rigid body holding boom coordinate ``x`` (0 = root, i = after flex_i)."""
        return int(np.searchsorted(self.hinge_x, x, side="right"))

    def body_start(self, i: int) -> float:
        """Boom coordinate of body ``i``'s origin (its proximal hinge; 0 for the root)."""
        return 0.0 if i == 0 else float(self.hinge_x[i - 1])


def chain_layout(boom: BoomParams) -> ChainLayout:
    """The Hencky chain layout of ``boom`` (``links`` segments)."""
    h = boom.length / boom.links
    return ChainLayout(boom.links, h, (np.arange(boom.links) + 0.5) * h, boom.length)


def _g(x: float) -> str:
    return f"{x + 0.0:.10g}"  # + 0.0 turns -0 into 0


def _vec(*xs: float) -> str:
    return " ".join(_g(x) for x in xs)


def _segment_inertial(mass: float, start: float, end: float) -> str:
    """A uniform slender rod [start, end] (body frame): mass, centre, μL³/12 about y and z."""
    seg = end - start
    i_bend = mass * seg**2 / 12.0
    i_axial = max(i_bend * 1e-6, 1e-9)  # Euler-Bernoulli: no rotary inertia about the axis
    return (f'<inertial pos="{_vec(0.5 * (start + end), 0, 0)}" mass="{_g(mass)}" '
            f'diaginertia="{_vec(i_axial, i_bend, i_bend)}"/>')


def model_xml(params: Params, *, stiffness_scale: float | np.ndarray, damping_coeff: float,
              header: str = "") -> str:
    """MJCF text of the chain for ``params`` with hinge stiffness ``stiffness_scale``·EI/h (one
    number for every hinge, or N of them, root to tip) and stiffness-proportional damping
    ``damping_coeff``·k (s).

    The cylinder is a force actuator on the tendon: its control is the cylinder force, set every
    physics step from the chamber pressures by :mod:`mjflex.plants.engine`.
    """
    b, sim = params.boom, params.sim
    lay = chain_layout(b)
    h, n = lay.h, lay.links
    mu = b.mass / b.length
    scales = np.asarray(stiffness_scale, dtype=float)
    uniform = scales.ndim == 0
    scales = np.broadcast_to(scales, (n,)) if uniform else scales
    if scales.shape != (n,) or not np.all(scales > 0.0):
        raise ValueError(f"stiffness_scale must be one or {n} positive numbers, "
                         f"got {stiffness_scale!r}")
    k = scales * b.EI / h
    c = damping_coeff * k
    pin_body = 0 if b.mount == "hub" else lay.body_of(b.l1)
    pin_local = b.l1 - lay.body_start(pin_body)
    radius = 0.1  # visual only: geoms carry no mass and make no contacts
    base = _vec(b.l0 * math.cos(b.alpha), 0.0, -b.l0 * math.sin(b.alpha))

    lines = [
        '<mujoco model="flexarm">',
        *(f"  {_HDR.format(t)}" for t in header.splitlines() if t),
        '  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>',
        f'  <option timestep="{_g(sim.timestep)}" integrator="implicitfast" '
        f'gravity="0 0 {_g(-b.gravity)}">',
        '    <flag contact="disable"/>',
        "  </option>",
        "  <default>",
        '    <joint type="hinge" axis="0 -1 0"/>',
        '    <geom type="capsule" size="0.08" contype="0" conaffinity="0" rgba="0.9 0.6 0.1 1"/>',
        '    <site size="0.05" rgba="0.2 0.2 0.9 1"/>',
        "  </default>",
        "  <worldbody>",
        '    <geom name="ground_marker" type="box" size="0.3 0.3 0.05" pos="0 0 -0.1" '
        'rgba="0.4 0.4 0.4 1"/>',
        "    <!-- cylinder base: distance l0 from the pivot, angle alpha below the X axis -->",
        f'    <site name="cyl_base" pos="{base}"/>',
    ]
    indent = "    "

    def body_lines(i: int, depth: str) -> list[str]:
        start, end = (0.0, lay.hinge_x[0]) if i == 0 else (
            lay.hinge_x[i - 1], lay.hinge_x[i] if i < n else b.length)
        seg = end - start
        out = []
        name = "root" if i == 0 else f"seg_{i}"
        pos = 0.0 if i == 0 else (start - (0.0 if i == 1 else lay.hinge_x[i - 2]))
        out.append(f'{depth}<body name="{name}" pos="{_vec(pos, 0, 0)}">')
        if i == 0:
            out.append(f"{depth}  <!-- rigid root segment [0, h/2]; theta is the boom angle -->")
            out.append(f'{depth}  <joint name="theta"/>')
        else:
            out.append(f'{depth}  <joint name="flex_{i}" stiffness="{_g(k[i - 1])}" '
                       f'damping="{_g(c[i - 1])}"/>')
        out.append(f"{depth}  {_segment_inertial(mu * seg, 0.0, seg)}")
        out.append(f'{depth}  <geom name="{name}_geom" fromto="{_vec(0, 0, 0, seg, 0, 0)}" '
                   f'size="{_g(radius)}"/>')
        if i == pin_body:
            where = "rigid hub (R_1 = 0)" if b.mount == "hub" else "flexible boom at l1"
            out.append(f"{depth}  <!-- cylinder pin on the {where} -->")
            out.append(f'{depth}  <site name="cyl_pin" pos="{_vec(pin_local, 0, 0)}"/>')
        if i < n:
            out.extend(body_lines(i + 1, depth + "  "))
        else:
            out.append(f'{depth}  <body name="payload" pos="{_vec(seg, 0, 0)}">')
            out.append(f'{depth}    <inertial pos="0 0 0" mass="{_g(b.payload)}" '
                       f'diaginertia="1e-9 1e-9 1e-9"/>')
            out.append(f'{depth}    <geom name="payload_geom" type="sphere" size="0.25" '
                       f'rgba="0.3 0.3 0.3 1"/>')
            out.append(f'{depth}    <site name="tip" pos="0 0 0"/>')
            out.append(f"{depth}  </body>")
        out.append(f"{depth}</body>")
        return out

    if uniform:
        stiffness = f"{_g(scales[0])} * EI/h = {_g(k[0])} N*m/rad"
    else:
        stiffness = (f"s_i * EI/h, EI/h = {_g(b.EI / h)} N*m/rad, s_i = "
                     f"{' '.join(f'{x:.6g}' for x in scales)} (flex_1 to flex_{n})")
    lines.append(f"{indent}<!-- boom: {n} rigid segments, hinges at (i - 1/2) h, h = {_g(h)} m;"
                 f" flex stiffness = {stiffness},"
                 f" damping = {_g(damping_coeff)} s * stiffness -->")
    lines.extend(body_lines(0, indent))
    lines += [
        "  </worldbody>",
        "  <tendon>",
        "    <!-- the hydraulic cylinder: its length is y (Eq. 8), its moment arm dy/dtheta -->",
        '    <spatial name="cylinder" width="0.06" rgba="0.2 0.6 0.9 1">',
        '      <site site="cyl_base"/>',
        '      <site site="cyl_pin"/>',
        "    </spatial>",
        "  </tendon>",
        "  <actuator>",
        "    <!-- force along the cylinder, + extends: ctrl + biasprm[2] * velocity, both set",
        "         every step from the chamber model (biasprm[2] = minus the friction's and the",
        "         stops' velocity slope, implicit in implicitfast; mjflex.plants.engine) -->",
        '    <general name="cylinder" tendon="cylinder" gainprm="1" biastype="affine" '
        'biasprm="0 0 0"/>',
        "  </actuator>",
        "</mujoco>",
        "",
    ]
    return "\n".join(lines)


@dataclass(frozen=True)
class ChainModes:
    """Modes of the chain with the root clamped: ``omega`` [rad/s], ``shapes`` (n, N+1) as
    transverse deflection at ``points`` (the hinges and the tip)."""

    omega: np.ndarray
    shapes: np.ndarray
    points: np.ndarray


def chain_modes(model: mujoco.MjModel, layout: ChainLayout, n: int = 2) -> ChainModes:
    """Generalised eigenproblem K v = ω² M v of the straight chain, root hinge clamped.

    M is MuJoCo's joint-space mass matrix (``mj_fullM``) at qpos = 0 without the ``theta`` row and
    column; K = diag(jnt_stiffness) of the elastic hinges. Gravity does not enter.
    """
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    mass = full[1:, 1:]
    stiff = np.diag(model.jnt_stiffness[1:])
    # K v = ω² M v as a standard symmetric problem on L⁻¹ K L⁻ᵀ, M = L Lᵀ (numpy alone: no
    # SciPy import for a plant's start-up); v = L⁻ᵀ y has vᵀ M v = 1, as scipy's eigh gives
    low_inv = np.linalg.inv(np.linalg.cholesky(mass))
    w2, y = np.linalg.eigh(low_inv @ stiff @ low_inv.T)
    w2, vecs = w2[:n], low_inv.T @ y[:, :n]
    points = np.append(layout.hinge_x, layout.length)
    # deflection of point p from small hinge angles v_j: Σ_{x_j < p} v_j (p − x_j)
    lever = np.clip(points[None, :] - layout.hinge_x[:, None], 0.0, None)  # (N, N+1)
    shapes = vecs.T @ lever
    shapes /= shapes[:, -1:]
    return ChainModes(np.sqrt(w2), shapes, points)


def mode_shape_mac(shape: np.ndarray, points: np.ndarray, length: float) -> float:
    """Modal assurance criterion of ``shape`` at ``points`` against φ1 (Eq. 10) there."""
    phi = mode_shape(points, length)
    return float((shape @ phi) ** 2 / ((shape @ shape) * (phi @ phi)))


@dataclass(frozen=True)
class ChainTuning:
    """The tuned chain for one parameter set, with what the tuning found."""

    stiffness_scale: float  # the uniform s (k = s EI / h) tuned at TUNING_PAYLOAD; the
    #   chain's own for N < 6, else the reference the distribution replaces
    damping_coeff: float  # b in c = b k [s]
    omega: np.ndarray  # first two chain frequencies at the run's payload [rad/s]
    exact_rad_s: float  # exact first frequency at the run's payload
    first_mode_damping: float  # ζ1 = b ω1 / 2 implied by the stiffness-proportional damping
    mac: float  # first chain mode vs φ1
    xml: str
    stiffness_scales: np.ndarray  # (N,) the hinges' s_i (k_i = s_i EI / h), root to tip
    distribution: str  # which s_i and why (mjflex.chain_tuning.HingeDistribution)


def _compile(xml: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(xml)


def tune_chain(params: Params) -> ChainTuning:
    """Take the hinge stiffness distribution for the chain's N
    (:func:`mjflex.chain_tuning.hinge_distribution`; for N < 6 one scale, tuned on mode 1 at
    :data:`TUNING_PAYLOAD`), then set the damping for ``params`` (ζ2 = ``structural_damping``
    at the chain's 2nd mode) and build the final MJCF."""
    from mjflex.chain_tuning.distribution import hinge_distribution  # scipy.optimize only to fit

    b = params.boom
    lay = chain_layout(b)
    ref = params.replace(payload=TUNING_PAYLOAD)
    omega_ref = chain_modes(_compile(model_xml(ref, stiffness_scale=1.0, damping_coeff=0.0)),
                            lay, 1).omega[0]
    scale = (exact_frequency(b.length, b.mass, b.EI, TUNING_PAYLOAD) / omega_ref) ** 2
    dist = hinge_distribution(b)
    scales = np.full(lay.links, scale) if dist.scales is None else dist.scales
    stiffness = scale if dist.scales is None else scales
    modes = chain_modes(_compile(model_xml(params, stiffness_scale=stiffness, damping_coeff=0.0)),
                        lay, 2)
    coeff = 2.0 * b.structural_damping / modes.omega[1]
    if dist.scales is None:
        how = (f"hinge stiffness scale {scale:.8g} tuned so the clamped first mode with "
               f"m_p = {TUNING_PAYLOAD:g} kg matches the exact beam ({dist.reason})")
    else:
        how = (f"hinge stiffness s_i * EI/h per hinge, one set for every payload "
               f"(mjflex.chain_tuning.hinge_distribution, {dist.kind}): {dist.reason}")
    header = (f"flexarm: generated by `mjflex model` (mjflex.mjcf.tune_chain); do not edit.\n"
              f"parameters: {_describe(params)}\n"
              f"{how}\n"
              f"chain modes at this payload: {modes.omega[0]:.6g}, {modes.omega[1]:.6g} rad/s; "
              f"damping {b.structural_damping:g} at mode 2 -> {coeff:.6g} s x stiffness")
    xml = model_xml(params, stiffness_scale=stiffness, damping_coeff=coeff, header=header)
    return ChainTuning(
        stiffness_scale=scale, damping_coeff=coeff, omega=modes.omega,
        exact_rad_s=exact_frequency(b.length, b.mass, b.EI, b.payload),
        first_mode_damping=0.5 * coeff * modes.omega[0],
        mac=mode_shape_mac(modes.shapes[0], modes.points, b.length), xml=xml,
        stiffness_scales=np.array(scales), distribution=f"{dist.kind}: {dist.reason}")


def _describe(params: Params) -> str:
    defaults = Params().flat()
    changed = {k: v for k, v in params.flat().items() if v != defaults[k]}
    if not changed:
        return "paper preset (Table 1, m_p = 400 kg, N = 10), all defaults"
    return "paper preset with " + ", ".join(f"{k}={v}" for k, v in changed.items())


def load_model(params: Params) -> tuple[mujoco.MjModel, ChainTuning]:
    """Compile the tuned chain for ``params``."""
    tuning = tune_chain(params)
    return _compile(tuning.xml), tuning


def write_model(params: Params, path: str | Path) -> ChainTuning:
    """Write the tuned MJCF for ``params`` to ``path``."""
    tuning = tune_chain(params)
    Path(path).write_text(tuning.xml, encoding="utf-8")
    return tuning
