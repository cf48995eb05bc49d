"""What a controller is told: its belief, apart from the plant's truth (DESIGN, "Belief and truth").

The plant runs on the truth (``--set``, a scenario's ``[params]``); the controller designs from
its belief and measures the rest with its sensors. By default the belief is the truth of every
``known`` parameter (lengths, areas, mounting, spool travel, relief and supply settings: what
drawings and datasheets give) and the preset's value of every ``uncertain`` one
(:data:`mjflex.params.UNCERTAIN`: β_e, friction, leakage, the valve's gain, overlap and dynamics,
EI, ..., and the payload, only as the preset's nominal: a controller estimates it from its
sensors). Then, later ones winning, a belief file (``--belief-file``: the ``belief`` of another
run's JSON, or of ``mjflex identify``), a scenario's ``[belief]`` table and ``--belief
NAME=VALUE``. Each value's origin is kept (:attr:`Belief.source`) and reported in a run's JSON
(``belief``, ``belief_source``).

    >>> from mjflex.belief import default_belief
    >>> from mjflex.presets import preset_params
    >>> truth = preset_params("realistic").replace(beta_e=1.0e9, supply_pressure=2.0e7)
    >>> b = default_belief(truth, "realistic")
    >>> b.params.hydraulics.beta_e == preset_params("realistic").hydraulics.beta_e
    True
    >>> b.params.hydraulics.supply_pressure, b.source["beta_e"], b.source["supply_pressure"]
    (20000000.0, 'preset', 'known')
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mjflex.errors import ParameterError
from mjflex.params import UNCERTAIN, ParamError, Params, check_value
from mjflex.presets import preset_params

__all__ = ["Belief", "SOURCES", "default_belief", "believe", "read_belief_file",
           "check_believable", "MAX_BELIEF_FILE_BYTES"]

# Where a believed value comes from, in the order they apply (a later one wins).
SOURCES = ("preset", "known", "file", "scenario", "--belief")


@dataclass(frozen=True)
class Belief:
    """The parameters a controller designs from (``params``) and where each value came from
    (``source``: name -> one of :data:`SOURCES`)."""

    params: Params
    source: dict[str, str] = field(default_factory=dict)

    def values(self) -> dict[str, Any]:
        """Every believed value by its ``--set`` name (the JSON's ``belief``)."""
        return self.params.flat()


def default_belief(truth: Params, preset: str) -> Belief:
    """The belief of a controller on a plant built on ``preset`` with parameters ``truth``:
    the truth of every known parameter, the preset's value of every uncertain one (the payload
    included, as the preset's nominal), but where the known configuration refuses the preset's
    value (a pump's flow on a preset without that pump): there the truth's, source ``known``."""
    nominal = preset_params(preset).flat()
    flat = truth.flat()
    changed = {name: nominal[name] for name in UNCERTAIN if flat[name] != nominal[name]}
    # A preset's value the crane's known configuration refuses (the pump flow of a preset
    # without that pump, when the truth has one) is no belief a controller could hold: the
    # value that configuration was given stands, reported as known with it.
    fixed: set[str] = set()
    while True:
        try:
            params = truth.replace(**changed)
            break
        except ParamError as exc:
            if exc.name not in changed:
                raise ParamError(f"the controller's belief (the preset's value of every "
                                 f"uncertain parameter) is refused: {exc}", name=exc.name
                                 ) from None
            del changed[exc.name]
            fixed.add(exc.name)
    source = {name: ("preset" if name in UNCERTAIN and name not in fixed else "known")
              for name in flat}
    return Belief(params, source)


def believe(belief: Belief, overrides: dict[str, Any], source: str | dict[str, str]) -> Belief:
    """``belief`` with ``overrides`` (name -> value) told from ``source`` (one of
    :data:`SOURCES`, or one per name): each value is checked as ``--set`` checks it, the
    combination as a plant's parameters are."""
    if not overrides:
        return belief
    sources = source if isinstance(source, dict) else dict.fromkeys(overrides, source)
    for name, value in overrides.items():
        told = sources.get(name, "--belief")
        if told not in SOURCES:
            raise ValueError(f"belief source must be one of {', '.join(SOURCES)}, got {told!r}")
        check_believable(name, f"belief ({told})")
        try:
            check_value(name, value)
        except ParamError as exc:
            raise ParamError(f"belief ({told}): {exc}", name=exc.name) from None
    params = _built(belief.params, overrides, "as told")
    return Belief(params, {**belief.source,
                           **{name: sources.get(name, "--belief") for name in overrides}})


def _built(base: Params, changes: dict[str, Any], why: str) -> Params:
    try:
        return base.replace(**changes)
    except ParamError as exc:
        raise ParamError(f"the controller's belief ({why}) is not a crane the parameter checks "
                         f"accept: {exc}", name=exc.name) from None


def check_believable(name: str, where: str) -> None:
    """Refuse telling a controller ``name`` when it is one of the run's own settings (the
    control rate it runs at, the physics step, the sensors' class and seed: ``sim``
    parameters), which the controller is given as they are, not believed."""
    group, _ = Params.field_info(name)
    if group == "sim":
        raise ParamError(f"{where}: {name} is a setting of the run (the controller runs with "
                         "it as set), not a belief; --set it", name=name)


# A belief file is a run's JSON (tens of kB) or mjflex identify's: read at most this much.
MAX_BELIEF_FILE_BYTES = 16 * 2**20


def read_belief_file(path: str | Path) -> dict[str, Any]:
    """The ``belief`` table of a JSON file (a run's ``--json`` output, or ``mjflex identify``'s):
    name -> value, its uncertain parameters only (:data:`mjflex.params.UNCERTAIN`: what such a
    file has to tell; the known ones are the crane's, as built). A file that is not a regular
    file, is larger than :data:`MAX_BELIEF_FILE_BYTES`, cannot be read, is not JSON or has no
    ``belief`` object of parameter names raises :class:`~mjflex.errors.ParameterError` naming
    the file."""
    path = Path(path)
    where = f"--belief-file {path}"
    try:
        if not path.exists():
            raise ParameterError(f"{where}: no such file")
        if not path.is_file():
            raise ParameterError(f"{where}: not a regular file (a run's --json output is one)")
        with open(path, "rb") as fh:
            raw = fh.read(MAX_BELIEF_FILE_BYTES + 1)
    except OSError as exc:
        raise ParameterError(f"{where}: cannot read it ({exc.strerror or exc})") from None
    if len(raw) > MAX_BELIEF_FILE_BYTES:
        raise ParameterError(f"{where}: larger than {MAX_BELIEF_FILE_BYTES // 2**20} MiB (a "
                             "run's JSON is tens of kB)")
    try:
        doc = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ParameterError(f"{where}: not a JSON file ({exc})") from None
    table = doc.get("belief") if isinstance(doc, dict) else None
    if not isinstance(table, dict):
        raise ParameterError(f"{where}: no 'belief' object (a run's --json output or mjflex "
                             "identify's has one)")
    out: dict[str, Any] = {}
    kinds = {float: "a number", int: "an integer", bool: "true or false", str: "a string"}
    for name, value in table.items():
        try:
            _, f = Params.field_info(name)
        except ParamError as exc:
            raise ParamError(f"{where}: {exc}", name=name) from None
        if name not in UNCERTAIN:
            continue  # the crane as built: the truth's (and the run's own settings)
        kind = type(f.default)
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, kind) or isinstance(value, bool) != (kind is bool):
            raise ParamError(f"{where}: {name} must be {kinds.get(kind, kind.__name__)}, got "
                             f"{value!r}", name=name)
        if kind is float and not math.isfinite(value):
            raise ParamError(f"{where}: {name} must be finite, got {value!r}", name=name)
        out[name] = value
    return out
