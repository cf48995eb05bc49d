"""Each controller's gains and options: one frozen config holding every one with its default.

MuJoCo Playground's ``default_config()`` habit: ``HybridBackstepping.default_config()`` is a
:class:`HybridConfig`; a controller is built from a config, or from keyword overrides of its
default, and the design functions take the config (poles and gains in, design out). A name that
is not an option is refused, not ignored::

    >>> HybridConfig().replace(sliding_rat=200.0)
    Traceback (most recent call last):
    ...
    ValueError: unknown backstepping option 'sliding_rat' (did you mean 'sliding_rate'?); ...

Values are checked where they are used (the design functions), so a config built directly and
one built through a controller meet the same checks.

References
----------
Li & Khajepour, J. Sound Vib. 280 (2005) 759-775, Secs. 3-4.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar

from mjflex._text import suggest
from mjflex.controllers.surface import CASE_A, check_poles
from mjflex.table1 import NOMINAL_BETA, NOMINAL_PAYLOAD

__all__ = ["ControllerConfig", "ObserverConfig", "ModelBasedConfig", "HybridConfig",
           "DirectSMCConfig", "OpenLoopConfig", "CraneConfig", "configure"]

C = TypeVar("C", bound="ControllerConfig")


@dataclass(frozen=True)
class ControllerConfig:
    """Base of the configs: :meth:`replace` with names checked, :meth:`options` as a dict.

    Attributes
    ----------
    controller : str
        Class attribute, not an option: the name the error messages give the options' owner
        (``"controller"`` here; each config sets its controller's name).
    """

    controller: ClassVar[str] = "controller"

    @classmethod
    def option_names(cls) -> tuple[str, ...]:
        """Every option's name, in field order.

        Returns
        -------
        tuple of str
            The dataclass fields (the class attribute ``controller`` is not one).
        """
        return tuple(f.name for f in dataclasses.fields(cls))

    def replace(self: C, **changes: Any) -> C:
        """A copy with ``changes``; ValueError naming any name that is not an option.

        Parameters
        ----------
        **changes
            New values by option name (units as the fields').

        Returns
        -------
        ControllerConfig
            A new config of the same type (``__post_init__``'s checks run on it).

        Raises
        ------
        ValueError
            Naming every unknown option, with a close valid name where there is one, and the
            valid names.
        """
        names = self.option_names()
        unknown = [n for n in changes if n not in names]
        if unknown:
            hints = [f"'{n}'" + (f" ({hint})" if (hint := suggest(n, names)) else "")
                     for n in unknown]
            raise ValueError(f"unknown {self.controller} option{'s' if len(unknown) > 1 else ''} "
                             f"{', '.join(hints)}; valid: {', '.join(names)}")
        return dataclasses.replace(self, **changes)

    def options(self) -> dict[str, Any]:
        """Every option by name (shallow: nested configs stay objects).

        Returns
        -------
        dict
            ``{name: value}`` for every :meth:`option_names`.
        """
        return {n: getattr(self, n) for n in self.option_names()}


@dataclass(frozen=True)
class ObserverConfig(ControllerConfig):
    """Noise levels that set the steady-state Kalman gain of the modal observer
    (:func:`~.estimation.design_observer`); the defaults gave continuous-equivalent error poles
    ≈ −3 ± 2.9i and −36 ± 231i.

    These are the design's assumptions, not the plant's sensor model (``sensor_noise`` and
    ``sensor_resolution`` of :class:`~mjflex.params.Params`). The defaults are the prototype
    observer's (docs/controller.md §9): ``design_observer`` notes that much faster or slower
    gains did not work on the chain. Measured: on a default run (``RunSpec()``: MuJoCo plant,
    paper preset, 30 -> 60 deg, EI calibrated) the defaults give error poles -2.97 ± 2.89i
    and -35.6 ± 230.9i [1/s] (the run's ``observer_poles``).

    Attributes
    ----------
    sigma_torque : float
        Standard deviation of the white torque disturbance held over each control tick,
        entering like the cylinder torque [N·m] (default 1.0e3).
    sigma_theta : float
        Standard deviation of the joint encoder's noise [rad] (default 1.0e-3, 1 mrad).
    sigma_tip : float
        Standard deviation of the tip-deflection sensor's noise [m] (default 1.0e-3, 1 mm).
    """

    controller: ClassVar[str] = "observer"

    sigma_torque: float = 1.0e3  # N·m: white torque disturbance held over each tick
    sigma_theta: float = 1.0e-3  # rad: joint encoder noise
    sigma_tip: float = 1.0e-3  # m: tip-deflection sensor noise


def _observer_config(value: ObserverConfig | dict[str, float] | None) -> ObserverConfig:
    if isinstance(value, ObserverConfig):
        return value
    return ObserverConfig().replace(**(value or {}))


@dataclass(frozen=True)
class ModelBasedConfig(ControllerConfig):
    """What the two sliding-mode controllers share (:class:`~.model_based.ModelBasedController`):
    the surface's poles, the nominal model, and where the state comes from.

    Attributes
    ----------
    poles : tuple of complex
        Sliding-surface poles [1/s] (default ``CASE_A``: -5, -3 ± 5i, the paper's case A,
        Sec. 4.1; ``CASE_B`` is -8, -5 ± 5i). Checked and made complex on construction
        (three, finite, open left half plane, conjugate pairs; else
        :class:`~.surface.PoleError`).
    payload_hat : float
        m̂_p, the payload of the nominal model [kg] (default 400.0,
        :data:`~mjflex.table1.NOMINAL_PAYLOAD`, the paper's Sec. 4); replaced at reset by the
        identified payload when ``identify``.
    beta_hat : float
        β̂_e, the bulk modulus of the nominal model [Pa] (default 1.5e9,
        :data:`~mjflex.table1.NOMINAL_BETA`, the paper's Sec. 4).
    identify : bool
        At reset, replace ``payload_hat`` by the payload identified from the holding torque
        (averaged over the rest readings) and scale the model's EI so that its static tip sag
        equals the measured one (default False; ``RunSpec`` and the CLI turn it on for the
        MuJoCo plant, docs/controller.md §9).
    observer : bool
        Take (θ, q1, θ̇, q̇1) from the modal observer on θ, w and the pressures instead of the
        plant's raw states (default False; on for the MuJoCo plant as ``identify``).
    ei_hat : float or None
        The EI the controller believes before calibration [N·m²] (default None: the run's
        own ``EI``).
    observer_options : ObserverConfig
        The observer's noise levels (default ``ObserverConfig()``; a dict of its fields is
        accepted and checked).
    """

    controller: ClassVar[str] = "model-based"

    poles: tuple[complex, ...] = CASE_A  # sliding-surface poles [1/s] (Sec. 4.1, case A)
    payload_hat: float = NOMINAL_PAYLOAD  # kg, m̂_p of the nominal model (Sec. 4)
    beta_hat: float = NOMINAL_BETA  # Pa, β̂_e of the nominal model (Sec. 4)
    # at reset, replace payload_hat by the payload identified from the holding torque and scale
    # the model's EI so that its static tip sag equals the measured one
    identify: bool = False
    # take (θ, q1, θ̇, q̇1) from the modal observer on θ, w and the pressures, not the plant
    observer: bool = False
    # N·m², the EI the controller believes before calibration (None: the run's own EI)
    ei_hat: float | None = None
    observer_options: ObserverConfig = field(default_factory=ObserverConfig)

    def __post_init__(self) -> None:
        object.__setattr__(self, "poles", tuple(complex(z) for z in check_poles(self.poles)))
        object.__setattr__(self, "observer_options", _observer_config(self.observer_options))


@dataclass(frozen=True)
class HybridConfig(ModelBasedConfig):
    """Gains and options of the hybrid sliding-mode + backstepping controller
    (:func:`~.backstepping.design_hybrid`).

    The paper gives no gains; these defaults were chosen from the bounds and the sampling
    rate (docs/errata.md, "Gains k, ε, K1, η1, η2"; values and reasoning in
    docs/controller.md §5). Every attribute of :class:`ModelBasedConfig` too.

    Attributes
    ----------
    sliding_rate : float
        The boundary layer's rate k |λᵀĝ| / ε at the target [1/s] (default 300.0); sets ε.
        A few times slower than ``z_rate`` (docs/controller.md §5, "Why these rates").
    z_rate : float
        The rate β̂ (K1 + η2) of the backstepping error z [1/s] (default 700.0); sets K1.
        Capped by the sampled z-loop: ``design_hybrid`` refuses β_max (K1 + η2) T_s >= 1
        (β_max = 2e9 Pa, Table 1) and a rate too slow for Eq. 44's η2.
    k_margin : float
        The switching gain k over the worst reaching requirement across Table 1's payloads
        {0, 600} kg at the target [-] (default 1.5; must be >= 1). Per docs/controller.md §5
        it only sets where T_s saturates (ε follows it to keep ``sliding_rate``).
    spool_limit : float
        Spool travel the law is limited to, ± [m] (default 1.0e-3, the ``spool_max`` of
        both presets); the paper's law has none (deviation D3, docs/errata.md "What a
        valve needs").
    eta1_share : float
        The share of ``z_rate`` that β̂ η1 χ3² adds at χ3 = (static torque) x
        ``sliding_rate`` [-] (default 0.1, 10 %); sets η1.
    tv_rate_torque : str
        Ṫ_v predicted with the measured torque T_f (``"measured"``, default, deviation D2 of
        docs/controller.md) or with T_v as the printed Eqs. 42-43 (``"printed"``).
    """

    controller: ClassVar[str] = "backstepping"

    sliding_rate: float = 300.0  # 1/s: k |λᵀĝ| / ε, the boundary layer's rate at the target
    z_rate: float = 700.0  # 1/s: β̂ (K1 + η2), the rate of the backstepping error z
    k_margin: float = 1.5  # switching gain over the worst payload of Table 1 (>= 1)
    spool_limit: float = 1.0e-3  # m: spool travel (the paper has none)
    eta1_share: float = 0.1  # share of z_rate that η1 χ3² adds at the static torque's χ3
    tv_rate_torque: str = "measured"  # Ṫ_v predicted with T_f ("measured") or T_v ("printed")


@dataclass(frozen=True)
class DirectSMCConfig(ModelBasedConfig):
    """Gains and options of the direct sliding-mode baseline
    (:func:`~.direct_smc.design_direct_smc`).

    The paper gives no gains for it; the defaults give it the hybrid controller's two time
    scales on the same model, surface and poles, a fair baseline by construction
    (docs/controller.md §7, docs/errata.md "The direct sliding-mode baseline"). Every
    attribute of :class:`ModelBasedConfig` too.

    Attributes
    ----------
    c : float
        Rate of s on σ = ṡ + c s = 0 [1/s] (default 300.0, the hybrid's ``sliding_rate``).
    sigma_rate : float
        Rate of σ in its boundary layer, K |λᵀĝ| β̂ τ3 / φ at the target [1/s] (default 700.0,
        the hybrid's ``z_rate``); sets φ.
    spool_gain : float
        Switching amplitude K of the spool [m] (default 1.0e-5, 10 µm, as docs/controller.md
        §7 states; no reason for the value is given there).
    spool_limit : float
        Spool travel the law is limited to, ± [m] (default 1.0e-3, as the hybrid's).
    equivalent_control : bool
        Equivalent control x_eq plus the switching term (True, default); False: the bare
        switching law x_v = −K sat(σ/φ) sign(λᵀĝ), Fig. 7 taken literally.
    """

    controller: ClassVar[str] = "sliding-mode"

    c: float = 300.0  # 1/s: rate of s on σ = ṡ + c s = 0 (the hybrid's sliding_rate)
    sigma_rate: float = 700.0  # 1/s: rate of σ in its boundary layer (the hybrid's z_rate)
    spool_gain: float = 1.0e-5  # m: switching amplitude K of the spool
    spool_limit: float = 1.0e-3  # m: spool travel
    equivalent_control: bool = True  # False: the bare switching law of Fig. 7


@dataclass(frozen=True)
class OpenLoopConfig(ControllerConfig):
    """The open-loop valve step (Fig. 4).

    Attributes
    ----------
    spool : float or None
        The valve opening [m], its sign set by the move's direction (default None:
        :func:`~.open_loop.default_step_spool` at reset and at each new target, against the
        load the cylinder holds then). Must be finite (ValueError).
    travel_time : float
        The trip [s] the default spool aims at, a steady-flow estimate: the real trip takes
        longer (default 1.5; > 0, checked where the default spool is computed). The paper
        gives no spool for Fig. 4's step; 1.5 s is this project's choice of a move that is
        neither a jerk nor a crawl.
    """

    controller: ClassVar[str] = "open-loop"

    spool: float | None = None  # m, opening toward the target (None: default_step_spool)
    travel_time: float = 1.5  # s, the trip the default spool aims at

    def __post_init__(self) -> None:
        if self.spool is not None and not math.isfinite(self.spool):
            raise ValueError(f"spool must be finite, got {self.spool}")


@dataclass(frozen=True)
class CraneConfig(ControllerConfig):
    """Gains and options of the crane controller (:class:`~.crane.CraneController`), SI units.

    The defaults are the design docs/controller.md §10 describes; its ablation table measures
    what each part buys on the stress suite (``python benchmarks/crane_ablation.py``).

    Attributes
    ----------
    lam : float
        Position error -> velocity [1/s], the surface's slope (default 6).
    lam_i : float
        Integral of the position error [1/s²] (default 4; 0: none).
    speed_margin : float
        Share [-] of the fully open valve's speed at each angle the move plan may use
        (default 0.85).
    ramp_periods : int
        Acceleration ramps last this many first-mode periods (default 2; 0: ``min_ramp``).
    load_factor : float
        The planned acceleration's moment at most this many times the static weight moment
        [-] (default 3).
    min_ramp : float
        Shortest ramp [s] (default 0.15; light payloads have short periods).
    lift_decel : float
        A raising move decelerates at most this share [-] of the deceleration the load's
        weight gives at the move's highest angle, M g cos θ / Ĵ (default 0.8; 0: no cap).
        Braking a raising boom harder needs the rod side to hold it back, and a spool whose
        meter-out land is wider than its meter-in (``meter_out_ratio`` 3 as built) hardly
        throttles: the boom coasts ahead, the bore cavitates and the stop overshoots
        (measured: 2 deg on ``realistic`` 30 -> 60 deg).
    lift_decel_floor : float
        The cap never goes below this share [-] of the planned acceleration (default 0.25):
        near the vertical the weight gives no deceleration, and the rod side must.
    command_filter_hz : float
        First-order filter on the spool command [Hz] (default 20; 0: none).
    pressure_filter_hz : float
        First-order filter on the measured pressures [Hz] (default 50).
    theta_filter_hz : float
        Bandwidth of the α-β filter on θ [Hz] (default 15).
    deadband_ramp : float
        Share [-] of the valve's overlap below which the command ramps linearly up to the
        overlap jump (default 0.2).
    deadband_compensation : bool
        Jump the spool's overlap (default True; False: command as is).
    damping : float
        Active damping [-]: B = damping · √(k_h m_eff) (default 1; 0: no dashpot).
    inertia_feedforward : bool
        The dashpot ignores the planned acceleration's force (default True).
    load_filter_hz : float
        The load force's slow part [Hz], which the dashpot ignores (default 0.5).
    tip_gain : float
        Root rate per tip deflection's fast part / boom length [1/s] (default 0: off).
    hold_enter, hold_exit : float
        A finished move holds (valve centred, integral frozen) once |e| < ``hold_enter``
        [rad] (default 5e-4, 0.03 deg) and the boom is still, until |e| > ``hold_exit`` [rad]
        (default 1.4e-3, 0.08 deg); ``hold_enter`` 0: never holds.
    hold_rate : float
        |θ̇| under which a finished move may hold [rad/s] (default 3.5e-3, 0.2 deg/s).

    The EI, β_e, flow gain, leakage and overlap it designs with are its belief's (``Setup.
    params``, :mod:`mjflex.belief`), not options: ``--belief EI=...`` tells it another EI.
    """

    controller: ClassVar[str] = "crane"

    lam: float = 6.0  # 1/s: position error -> velocity (the surface's slope)
    lam_i: float = 4.0  # 1/s²: integral of the position error
    speed_margin: float = 0.85  # share of the fully open valve's speed the plan may use
    ramp_periods: int = 2  # acceleration ramps last this many first-mode periods
    load_factor: float = 3.0  # the planned acceleration's moment, x the static weight moment
    min_ramp: float = 0.15  # s: shortest ramp (light payloads have short periods)
    lift_decel: float = 0.8  # share of the weight's deceleration a raising move may plan (0: off)
    lift_decel_floor: float = 0.25  # share of the acceleration a raising deceleration keeps
    command_filter_hz: float = 20.0  # Hz: first-order filter on the spool command (0: none)
    pressure_filter_hz: float = 50.0  # Hz: first-order filter on the measured pressures
    theta_filter_hz: float = 15.0  # Hz: bandwidth of the α-β filter on θ
    deadband_ramp: float = 0.2  # of the overlap: |x| below it ramps linearly to the jump
    deadband_compensation: bool = True  # jump the spool's overlap (False: command as is)
    damping: float = 1.0  # active damping: B = damping · √(k_h m_eff) (0: no dashpot)
    inertia_feedforward: bool = True  # the dashpot ignores the planned acceleration's force
    load_filter_hz: float = 0.5  # Hz: the load force's slow part (what the dashpot ignores)
    tip_gain: float = 0.0  # 1/s: root rate per tip deflection's fast part / l (boom mode)
    hold_enter: float = 5e-4  # rad: a finished move holds within this error (0.03 deg)
    hold_exit: float = 1.4e-3  # rad: a hold controls again beyond this error (0.08 deg)
    hold_rate: float = 3.5e-3  # rad/s: the boom still enough to hold (0.2 deg/s)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                continue
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"crane option {f.name} must be a finite number >= 0, got "
                                 f"{value!r}")
        for name in ("speed_margin", "load_factor", "pressure_filter_hz", "theta_filter_hz"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"crane option {name} must be > 0, got {getattr(self, name)}")
        for name in ("speed_margin", "lift_decel_floor"):
            if getattr(self, name) > 1.0:
                raise ValueError(f"crane option {name} must be <= 1, got {getattr(self, name)}")
        if self.hold_exit < self.hold_enter:
            raise ValueError(f"crane option hold_exit ({self.hold_exit}) must be >= hold_enter "
                             f"({self.hold_enter})")


def configure(config_type: type[C], config: C | None, options: dict[str, Any]) -> C:
    """``config`` (or ``config_type()``) with ``options`` applied, names checked."""
    base = config if config is not None else config_type()
    if not isinstance(base, config_type):
        raise TypeError(f"config must be a {config_type.__name__}, got {type(base).__name__}")
    return base.replace(**options) if options else base
