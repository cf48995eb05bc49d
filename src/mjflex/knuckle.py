"""A second model: a knuckle boom (main boom + jib, each a tuned Hencky chain) with two cylinders.

``models/knuckle_boom.xml`` is :func:`knuckle_xml` of :class:`KnuckleBoom` (the defaults), written
by :func:`write_knuckle` and committed; a test fails if the file differs from the generator's
output. It declares its cylinders the way :mod:`mjflex.plants.cylinders` reads them (a ``general``
affine actuator ``cyl_<name>`` on a spatial tendon with the stroke as the tendon's ``range``,
per-cylinder areas as ``<numeric name="cyl_<name>/area_bore">``), so ``MujocoPlant(model=...)`` and
``mjflex simulate --model models/knuckle_boom.xml --controller open-loop`` run the hydraulic
layer on it.

The structure, in the x-z plane (gravity −z, hinge axes −y: a positive angle lifts):

- the main boom on the root hinge ``theta`` at the column top (the world origin), a chain of
  ``boom_links`` rigid segments with elastic hinges ``boom_flex_1..N`` at (i − ½) h (half
  segments at both ends), exactly as the single boom's chain (:mod:`mjflex.mjcf`, whose
  helpers build the segments here);
- the jib on the hinge ``knuckle`` at the boom tip (its angle relative to the boom), a chain
  ``jib_flex_1..M`` the same way, the point payload ``payload`` (site ``tip``) at its tip;
- the luffing cylinder ``cyl_boom`` from ``cyl_boom_base`` on the column to ``cyl_boom_pin`` on
  the boom (a lug below the boom axis, on the flexible chain: the ``beam`` mount), and the jib
  cylinder ``cyl_jib`` from ``cyl_jib_base`` on the boom (below its axis) to ``cyl_jib_pin`` on
  a lever under the jib's rigid root. Both extend to lift.

Each chain's hinge stiffness is k_i = s_i EI / h, tuned for that beam's own boundary conditions
(the chain's compliance is the midpoint rule of ∫ M M̄ / EI dx; :func:`attachment_correction`):

- the jib is held at its root by the lever and the cylinder (the moment is largest there) and
  carries the payload at its tip: the single boom's case, so it takes the single boom's
  per-hinge scales (:func:`mjflex.chain_tuning.hinge_distribution`: the clamped root's
  Euler-Maclaurin correction times a cubic fitted to the clamped and hinged modes 1-3 and the
  sag over 0-600 kg);
- the boom's root is a free hinge (no moment there: no root correction) and the two cylinder
  lugs put kinks in its moment: the lugs sit at segment centres (multiples of h, the midpoint
  rule's cell boundaries) and the hinges beside them get the Euler-Maclaurin kink correction.

With the cylinders locked (rigid links) the chain's first two modes are within 0.25 % of an
Euler-Bernoulli finite-element model of the frame (:func:`mjflex.fe.two_beam_frame_modes`) over
the stroke and 0-1000 kg (0.4 % and 0.6 % without the boom's correction; a lug off a segment
centre costs 1.5-5 %). Structural damping is stiffness proportional, c_i = b k_i, with b set by
``structural_damping`` at the knuckle boom's second locked mode (:func:`locked_modes`), as the
single boom's at its second mode.

The parameters (:class:`KnuckleBoom`) are assumptions for a small loader (knuckle-boom) crane
(EN 12999 type; 6 m + 4 m, 500 kg at the tip), each derived in its field's comment, not taken
from a data sheet: high-strength steel box sections (E = 210 GPa,
ρ = 7850 kg/m³, a factor 1.25 on the bare section's mass for end fittings, slide pads, hose
runs and cylinder lugs), cylinders sized to hold the payload at about a third of a 25 MPa
supply.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from scipy import linalg

from mjflex.mjcf import _g, _segment_inertial, _vec, chain_layout
from mjflex.params import BoomParams

__all__ = ["KnuckleBoom", "MODEL_PATH", "knuckle_xml", "write_knuckle", "beam_params",
           "cylinder_lengths", "locked_modes", "attachment_correction", "STEEL_E",
           "STEEL_DENSITY", "MASS_FACTOR", "box_section"]

MODEL_PATH = Path(__file__).resolve().parents[2] / "models" / "knuckle_boom.xml"

STEEL_E = 210e9  # Pa, structural steel (EN 1993-1-1, 3.2.6)
STEEL_DENSITY = 7850.0  # kg/m³ (EN 1991-1-1, Table A.4)
MASS_FACTOR = 1.25  # assumption: end fittings, slide pads, hoses, lugs on top of the bare box


def box_section(height: float, width: float, wall: float) -> tuple[float, float]:
    """(EI [N·m²], mass per length [kg/m]) of a rectangular steel tube bending about its width
    axis (height in the luffing plane), with :data:`MASS_FACTOR` on the steel's mass."""
    inner_h, inner_w = height - 2 * wall, width - 2 * wall
    second_moment = (width * height**3 - inner_w * inner_h**3) / 12.0
    area = width * height - inner_w * inner_h
    return STEEL_E * second_moment, MASS_FACTOR * STEEL_DENSITY * area


_BOOM_EI, _BOOM_MU = box_section(0.30, 0.20, 0.006)  # S700 box 300 x 200 x 6 mm
_JIB_EI, _JIB_MU = box_section(0.25, 0.16, 0.005)  # S700 box 250 x 160 x 5 mm


def _area(bore: float, rod: float) -> tuple[float, float]:
    a1 = math.pi * bore**2 / 4.0
    return a1, a1 - math.pi * rod**2 / 4.0


@dataclass(frozen=True)
class KnuckleBoom:
    """Parameters of the knuckle boom (SI units, angles in rad; positions in the x-z plane as
    (along, normal) of the frame named).

    Defaults: assumptions for a small loader crane; at the rest pose (boom 30°, jib
    horizontal, 9.2 m reach) the cylinders hold the payload at ~9 MPa net bore pressure, about
    a third of a 25 MPa supply.
    """

    boom_length: float = 6.0  # m, main (inner) boom, pivot to knuckle
    boom_EI: float = round(_BOOM_EI, -3)  # N·m²: box 300 x 200 x 6 mm -> 1.591e7
    boom_mass: float = round(_BOOM_MU * 6.0, 1)  # kg: 1.25 x 46.0 kg/m x 6 m -> 344.8
    boom_links: int = 10
    jib_length: float = 4.0  # m, jib (outer boom), knuckle to payload
    jib_EI: float = round(_JIB_EI, -3)  # N·m²: box 250 x 160 x 5 mm -> 7.46e6
    jib_mass: float = round(_JIB_MU * 4.0, 1)  # kg: 1.25 x 31.4 kg/m x 4 m -> 157.0
    jib_links: int = 8  # h = 0.5 m: the jib's highest chain mode ~1.2e4 rad/s (dt 1e-4 s)
    payload: float = 500.0  # kg at the jib tip (about half the rated load at 10 m)
    boom_base: tuple[float, float] = (0.2, -1.5)  # world: cylinder base on the column
    boom_pin: tuple[float, float] = (1.2, -0.3)  # boom frame: lug under the boom
    jib_base: tuple[float, float] = (3.6, -0.4)  # boom frame: lug under the boom
    jib_pin: tuple[float, float] = (0.0, -0.45)  # jib frame: lever under the knuckle
    boom_cylinder: tuple[float, float] = (0.10, 0.06)  # m: bore, rod diameter
    jib_cylinder: tuple[float, float] = (0.09, 0.05)  # m: bore, rod diameter
    theta_range: tuple[float, float] = (math.radians(-5.0), math.radians(75.0))
    knuckle_range: tuple[float, float] = (math.radians(-60.0), math.radians(20.0))
    rest: tuple[float, float] = (math.radians(30.0), math.radians(-30.0))  # theta, knuckle
    structural_damping: float = 0.005  # damping ratio at the locked second mode
    gravity: float = 9.81
    timestep: float = 1e-4

    def boom(self) -> BoomParams:
        """The main boom as a :class:`BoomParams` (for the chain helpers and the FE model)."""
        return beam_params(self.boom_length, self.boom_mass, self.boom_EI, self.boom_links,
                           self.gravity)

    def jib(self) -> BoomParams:
        """The jib as a :class:`BoomParams`, its payload the knuckle boom's."""
        return beam_params(self.jib_length, self.jib_mass, self.jib_EI, self.jib_links,
                           self.gravity, self.payload)


def beam_params(length: float, mass: float, EI: float, links: int, gravity: float,
                payload: float = 0.0) -> BoomParams:
    """A :class:`BoomParams` for one beam of the frame (mounting fields unused)."""
    return BoomParams(length=length, mass=mass, EI=EI, links=links, gravity=gravity,
                      payload=payload, l1=min(1.0, 0.5 * length))


def _rot(angle: float, v: tuple[float, float]) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def cylinder_lengths(kb: KnuckleBoom, theta: float, knuckle: float) -> tuple[float, float]:
    """Lengths [m] of the two cylinders with both beams straight (the stroke's geometry)."""
    pin = _rot(theta, kb.boom_pin)
    y_boom = float(np.linalg.norm(pin - np.array(kb.boom_base)))
    b = np.array([kb.boom_length, 0.0]) + _rot(knuckle, kb.jib_pin)
    y_jib = float(np.linalg.norm(b - np.array(kb.jib_base)))
    return y_boom, y_jib


def attachment_correction(links: int, h: float, points: list[float]) -> np.ndarray:
    """Hinge scales s_i (k_i = s_i EI / h) that correct the midpoint rule of a Hencky chain for
    the kinks a point force puts in the bending moment, at ``points`` [m] along the beam.

    The chain's compliance Σ h f(x_i) / s_i (f = M M̄ / EI, hinges at x_i = (i − ½) h) is the
    midpoint rule of ∫ f dx. On each smooth piece [a, b] it misses (h²/24)(f'(b) − f'(a))
    (Euler-Maclaurin) when a and b are cell boundaries, i.e. multiples of h: the segments'
    centres. A point force (a cylinder's pin) makes f' jump there, so the pieces' end terms do
    not cancel; with the one-sided estimates f'(b∓) = ±(2 f_1 − 3 f_2 + f_3) / h from the three
    hinges on that side (h/2, 3h/2, 5h/2 away; two hinges: ±(f_1 − f_2) / h) they are the
    compliance changes +1/12, −1/8, +1/24 (two: +1/24, −1/24) on those hinges, on both sides
    of each point: the single boom's root correction (:func:`mjflex.chain_tuning.root_correction`,
    one side) at an interior kink. A hinged root (M = 0 there) and a free or hinged tip have
    f' = 0 and need none. Raises ValueError for a point that is not at a segment centre.
    """
    delta = np.zeros(links)
    for b in points:
        i = round(b / h)
        if abs(b - i * h) > 1e-9 * h or not 0 < i < links:
            raise ValueError(f"an attachment at {b:g} m is not at an inner segment centre "
                             f"(a multiple of h = {h:g} m): the chain cannot correct its kink")
        for side in ((i - 1, i - 2, i - 3), (i, i + 1, i + 2)):
            hinges = [j for j in side if 0 <= j < links]
            weights = ((1 / 12, -1 / 8, 1 / 24) if len(hinges) == 3 else
                       (1 / 24, -1 / 24) if len(hinges) == 2 else ())
            for j, w in zip(hinges, weights, strict=False):
                delta[j] += w
    return 1.0 / (1.0 + delta)


def _hinge_scales(beam: BoomParams) -> tuple[np.ndarray, str]:
    from mjflex.chain_tuning.distribution import hinge_distribution

    dist = hinge_distribution(beam)
    if dist.scales is None:  # N < 6: one scale; keep EI/h (the chain within ~0.3 %)
        return np.ones(beam.links), dist.kind
    return np.array(dist.scales), dist.kind


def _chain_lines(prefix: str, beam: BoomParams, k: np.ndarray, c: np.ndarray, joint: str,
                 pos: float, sites: list[tuple[float, float, str]], depth: str,
                 tail: list[str]) -> list[str]:
    """The bodies of one chain, root first; ``sites`` (x along the beam, normal offset, name)
    go on the rigid body holding x; ``tail`` (lines) nests inside the last body at the tip."""
    lay = chain_layout(beam)
    n, mu = lay.links, beam.mass / beam.length
    by_body: dict[int, list[tuple[float, float, str]]] = {}
    for x, z, name in sites:
        by_body.setdefault(lay.body_of(x), []).append((x, z, name))
    out: list[str] = []
    closers: list[str] = []
    for i in range(n + 1):
        start = lay.body_start(i)
        end = lay.hinge_x[i] if i < n else beam.length
        seg = end - start
        name = f"{prefix}_root" if i == 0 else f"{prefix}_seg_{i}"
        at = pos if i == 0 else start - lay.body_start(i - 1)
        d = depth + "  " * i
        out.append(f'{d}<body name="{name}" pos="{_vec(at, 0, 0)}">')
        if i == 0:
            out.append(f'{d}  <joint name="{joint}"/>')
        else:
            out.append(f'{d}  <joint name="{prefix}_flex_{i}" stiffness="{_g(k[i - 1])}" '
                       f'damping="{_g(c[i - 1])}"/>')
        out.append(f"{d}  {_segment_inertial(mu * seg, 0.0, seg)}")
        out.append(f'{d}  <geom name="{name}_geom" fromto="{_vec(0, 0, 0, seg, 0, 0)}"/>')
        for x, z, site in by_body.get(i, []):
            out.append(f'{d}  <site name="{site}" pos="{_vec(x - start, 0, z)}"/>')
        closers.append(f"{d}</body>")
        if i == n:
            out.extend(f"{d}  {line}" for line in tail)
    out.extend(reversed(closers))
    return out


def knuckle_xml(kb: KnuckleBoom | None = None, *, damping_coeff: float | None = None,
                header: str = "") -> str:
    """MJCF text of the knuckle boom. ``damping_coeff`` b [s] (c_i = b k_i): ``None`` computes
    it from the locked second mode (``structural_damping``) and writes the generator's header
    with the chain's modes; the file is then ``models/knuckle_boom.xml``."""
    kb = KnuckleBoom() if kb is None else kb
    if damping_coeff is None:
        return _tuned_xml(kb)
    boom, jib = kb.boom(), kb.jib()
    sb = attachment_correction(boom.links, boom.length / boom.links,
                               [kb.boom_pin[0], kb.jib_base[0]])
    kind_b = "hinged root; Euler-Maclaurin kink correction at the two cylinder lugs"
    sj, kind_j = _hinge_scales(jib)
    kbm = sb * boom.EI / (boom.length / boom.links)
    kj = sj * jib.EI / (jib.length / jib.links)
    y_boom = [cylinder_lengths(kb, t, kb.rest[1])[0] for t in kb.theta_range]
    y_jib = [cylinder_lengths(kb, kb.rest[0], p)[1] for p in kb.knuckle_range]
    a_boom, a_jib = _area(*kb.boom_cylinder), _area(*kb.jib_cylinder)
    payload = [
        f'<body name="payload" pos="{_vec(0.5 * jib.length / jib.links, 0, 0)}">',
        f'  <inertial pos="0 0 0" mass="{_g(kb.payload)}" diaginertia="1e-9 1e-9 1e-9"/>',
        '  <geom name="payload_geom" type="sphere" size="0.2" rgba="0.3 0.3 0.3 1"/>',
        '  <site name="tip" pos="0 0 0"/>',
        "</body>",
    ]
    jib_lines = _chain_lines("jib", jib, kj, damping_coeff * kj, "knuckle",
                             0.5 * boom.length / boom.links,
                             [(kb.jib_pin[0], kb.jib_pin[1], "cyl_jib_pin")], "", payload)
    boom_lines = _chain_lines(
        "boom", boom, kbm, damping_coeff * kbm, "theta", 0.0,
        [(kb.boom_pin[0], kb.boom_pin[1], "cyl_boom_pin"),
         (kb.jib_base[0], kb.jib_base[1], "cyl_jib_base")], "    ", jib_lines)
    qpos = np.zeros(2 + boom.links + jib.links)
    qpos[0], qpos[1 + boom.links] = kb.rest
    lines = [
        '<mujoco model="knuckle_boom">',
        *(f"  <!-- {t} -->" for t in header.splitlines() if t),
        '  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>',
        f'  <option timestep="{_g(kb.timestep)}" integrator="implicitfast" '
        f'gravity="0 0 {_g(-kb.gravity)}">',
        '    <flag contact="disable"/>',
        "  </option>",
        "  <default>",
        '    <joint type="hinge" axis="0 -1 0"/>',
        '    <geom type="capsule" size="0.07" contype="0" conaffinity="0" rgba="0.9 0.6 0.1 1"/>',
        '    <site size="0.05" rgba="0.2 0.2 0.9 1"/>',
        "  </default>",
        "  <custom>",
        "    <!-- per-cylinder hydraulic parameters (mjflex.plants.cylinders): the areas; the rest",
        "         (supply, valve, oil, friction, stops) from the plant's Params -->",
        f'    <numeric name="cyl_boom/area_bore" data="{_g(a_boom[0])}"/>',
        f'    <numeric name="cyl_boom/area_rod" data="{_g(a_boom[1])}"/>',
        f'    <numeric name="cyl_jib/area_bore" data="{_g(a_jib[0])}"/>',
        f'    <numeric name="cyl_jib/area_rod" data="{_g(a_jib[1])}"/>',
        "  </custom>",
        "  <worldbody>",
        '    <geom name="column" type="box" size="0.15 0.15 0.9" pos="0 0 -0.9" '
        'rgba="0.4 0.4 0.4 1"/>',
        f'    <site name="cyl_boom_base" pos="{_vec(kb.boom_base[0], 0, kb.boom_base[1])}"/>',
        f"    <!-- boom: {boom.links} segments, h = {_g(boom.length / boom.links)} m, "
        f"EI = {_g(boom.EI)} N*m^2, {_g(boom.mass)} kg; stiffness s_i * EI/h ({kind_b}), "
        f"s_i = {' '.join(f'{x:.6g}' for x in sb)} -->",
        f"    <!-- jib: {jib.links} segments, h = {_g(jib.length / jib.links)} m, "
        f"EI = {_g(jib.EI)} N*m^2, {_g(jib.mass)} kg; stiffness s_i * EI/h ({kind_j}), "
        f"s_i = {' '.join(f'{x:.6g}' for x in sj)}; damping {_g(damping_coeff)} s x "
        "stiffness -->",
        *boom_lines,
        "  </worldbody>",
        "  <tendon>",
        "    <!-- the cylinders: tendon length = cylinder length y, range = stroke (not a MuJoCo",
        "         limit: the hydraulic layer's end stops act there) -->",
        f'    <spatial name="cyl_boom" range="{_vec(*y_boom)}" limited="false" width="0.05" '
        'rgba="0.2 0.6 0.9 1">',
        '      <site site="cyl_boom_base"/>',
        '      <site site="cyl_boom_pin"/>',
        "    </spatial>",
        f'    <spatial name="cyl_jib" range="{_vec(*y_jib)}" limited="false" width="0.04" '
        'rgba="0.2 0.6 0.9 1">',
        '      <site site="cyl_jib_base"/>',
        '      <site site="cyl_jib_pin"/>',
        "    </spatial>",
        "  </tendon>",
        "  <actuator>",
        "    <!-- force along each cylinder, + extends: ctrl + biasprm[2] * velocity, set every",
        "         physics step by the hydraulic layer (mjflex.plants.engine) -->",
        '    <general name="cyl_boom" tendon="cyl_boom" gainprm="1" biastype="affine" '
        'biasprm="0 0 0"/>',
        '    <general name="cyl_jib" tendon="cyl_jib" gainprm="1" biastype="affine" '
        'biasprm="0 0 0"/>',
        "  </actuator>",
        "  <keyframe>",
        f'    <key name="rest" qpos="{_vec(*qpos)}"/>',
        "  </keyframe>",
        "</mujoco>",
        "",
    ]
    return "\n".join(lines)


def locked_modes(model: mujoco.MjModel, qpos: np.ndarray | None = None,
                 n: int | None = None) -> np.ndarray:
    """Natural frequencies [rad/s] of a model with its ``cyl_*`` cylinders locked (rigid links),
    linearised at ``qpos`` (default: keyframe 0) with every elastic joint straight: K v = ω² M v
    on the null space of the cylinders' length Jacobian (MuJoCo's actuator moments), M from
    ``mj_fullM``, K = the joints' stiffness. Gravity does not enter. Lowest ``n`` (all if None).
    """
    data = mujoco.MjData(model)
    data.qpos[:] = model.key_qpos[0] if qpos is None else qpos
    stiff = model.jnt_stiffness[model.dof_jntid]
    data.qpos[model.jnt_qposadr[model.dof_jntid[stiff > 0]]] = 0.0
    mujoco.mj_forward(model, data)
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    moment = np.zeros((model.nu, model.nv))
    mujoco.mju_sparse2dense(moment, data.actuator_moment, data.moment_rownnz,
                            data.moment_rowadr, data.moment_colind)
    cyl = [i for i in range(model.nu) if (model.actuator(i).name or "").startswith("cyl_")]
    basis = linalg.null_space(moment[cyl])
    k_r = basis.T @ np.diag(stiff) @ basis
    m_r = basis.T @ mass @ basis
    w2 = linalg.eigh(k_r, m_r, eigvals_only=True)
    w = np.sqrt(np.clip(w2, 0.0, None))
    return w if n is None else w[:n]


def _tuned_xml(kb: KnuckleBoom) -> str:
    undamped = mujoco.MjModel.from_xml_string(knuckle_xml(kb, damping_coeff=0.0))
    w = locked_modes(undamped)
    coeff = 2.0 * kb.structural_damping / w[1]
    dt_limit = 2.0 / w[-1]
    header = (
        "knuckle_boom: generated by mjflex.knuckle.write_knuckle (KnuckleBoom defaults); do not "
        "edit.\n"
        f"main boom {_g(kb.boom_length)} m, {_g(kb.boom_mass)} kg, EI {_g(kb.boom_EI)} N*m^2, "
        f"{kb.boom_links} links; jib {_g(kb.jib_length)} m, {_g(kb.jib_mass)} kg, EI "
        f"{_g(kb.jib_EI)} N*m^2, {kb.jib_links} links; payload {_g(kb.payload)} kg\n"
        f"cylinders locked, at the rest keyframe: modes {w[0]:.6g}, {w[1]:.6g} rad/s; highest "
        f"{w[-1]:.5g} rad/s (explicit stiffness step limit 2/w = {dt_limit:.3g} s, timestep "
        f"{_g(kb.timestep)} s)\n"
        f"damping {kb.structural_damping:g} at the locked mode 2 -> {coeff:.6g} s x stiffness")
    return knuckle_xml(kb, damping_coeff=coeff, header=header)


def write_knuckle(path: str | Path = MODEL_PATH, kb: KnuckleBoom | None = None) -> str:
    """Write :func:`knuckle_xml` to ``path`` (default ``models/knuckle_boom.xml``); returns it."""
    xml = knuckle_xml(kb)
    Path(path).write_text(xml, encoding="utf-8")
    return xml
