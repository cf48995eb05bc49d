"""The stress suite's tables (:mod:`mjflex.robustness`): pass rates over the feasible cases and
the per-class table with the peer beside."""

from __future__ import annotations

import math
from typing import Any

from mjflex.robustness_cases import CLASSES, DRAWN_CLASSES

__all__ = ["pass_rate", "summarize", "table"]


def pass_rate(verdicts: list[dict[str, Any]]) -> dict[str, Any]:
    """Passes over the feasible cases.

    Parameters
    ----------
    verdicts : list of dict
        :func:`judge`'s verdicts (of one controller).

    Returns
    -------
    dict
        ``cases``, ``feasible``, ``passed``, ``infeasible`` and ``rate`` (passed / feasible;
        None with no feasible case).
    """
    feasible = [v for v in verdicts if v["feasible"]]
    passed = sum(v["pass"] for v in feasible)
    return {"cases": len(verdicts), "feasible": len(feasible), "passed": passed,
            "infeasible": len(verdicts) - len(feasible),
            "rate": passed / len(feasible) if feasible else None}


def summarize(verdicts: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per class: cases, feasible, passed, infeasible and the worst numbers.

    Parameters
    ----------
    verdicts : list of dict
        :func:`judge`'s verdicts of one controller (:func:`run_suite`).

    Returns
    -------
    list of dict
        One row per class present, named classes first (:data:`CLASSES`, then
        :data:`DRAWN_CLASSES`): ``class``, ``drawn``, ``cases``, ``feasible``, ``passed``,
        ``infeasible`` and the largest magnitude over the class's feasible runs of each
        number (None if none has it): ``worst_settle_ratio`` [-], ``worst_settling_s`` [s],
        ``worst_final_error_deg`` [deg], ``worst_vibration_m`` [m], ``worst_hunting_per_s``
        [1/s], ``worst_recovery_s`` [s] and ``worst_deviation_deg`` [deg].
    """
    rows = []
    for cls in CLASSES + DRAWN_CLASSES:
        vs = [v for v in verdicts if v["class"] == cls]
        if not vs:
            continue

        def worst(key: str, vs: list = vs) -> float | None:
            vals = [abs(v[key]) for v in vs if v.get(key) is not None]
            return max(vals) if vals else None

        rows.append({"class": cls, "drawn": cls in DRAWN_CLASSES, **pass_rate(vs),
                     "worst_settle_ratio": worst("settle_ratio"),
                     "worst_settling_s": worst("settling_time_s"),
                     "worst_final_error_deg": worst("final_error_deg"),
                     "worst_vibration_m": worst("vibration_m"),
                     "worst_hunting_per_s": worst("hunting_per_s"),
                     "worst_recovery_s": worst("recovery_s"),
                     "worst_deviation_deg": worst("max_deviation_deg")})
    return rows


def _ratio(r: dict[str, Any] | None) -> str:
    return "-" if r is None else f"{r['passed']}/{r['feasible']}"


def _rate(r: dict[str, Any]) -> str:
    pct = "-" if r["rate"] is None else f"{100 * r['rate']:.0f} %"
    return (f"{r['passed']}/{r['feasible']} feasible cases pass ({pct}), {r['infeasible']} "
            "infeasible")


def table(rows: list[dict[str, Any]], title: str, controller: str = "crane",
          peer_rows: list[dict[str, Any]] | None = None, peer: str | None = None) -> str:
    """A Markdown table of :func:`summarize`'s rows, the peer's passes beside.

    Parameters
    ----------
    rows : list of dict
        :func:`summarize`'s rows of the controller under test.
    title : str
        The heading (``### title``).
    controller : str
        Its name (the column heads).
    peer_rows : list of dict, optional
        :func:`summarize`'s rows of the peer on the same cases (its column: passed/feasible).
    peer : str, optional
        The peer's name.

    Returns
    -------
    str
        The heading, one line per class (passes over feasible cases of each controller, the
        infeasible count, which depends on the plant only, then the worst numbers of the
        controller under test: settling [s] with its ratio to the limit, final error [deg],
        tip vibration [mm], hunting [1/s], recovery [s]; ``-`` for a missing number,
        ``never`` for an infinite one) and a last line per controller of its pass rate.

    Examples
    --------
    >>> from mjflex.robustness import summarize, table
    >>> v = [{"class": "move", "feasible": True, "pass": True, "settle_ratio": 0.5},
    ...      {"class": "move", "feasible": False, "pass": False}]
    >>> print(table(summarize(v), "demo").splitlines()[-1])
    crane: 1/1 feasible cases pass (100 %), 1 infeasible
    """
    def f(v: float | None, fmt: str, scale: float = 1.0) -> str:
        return "-" if v is None else ("never" if v == math.inf else format(v * scale, fmt))
    with_peer = peer_rows is not None and peer is not None
    peer_by = {r["class"]: r for r in peer_rows or []}
    head = f"| class | {controller} pass" + (f" | {peer} pass" if with_peer else "")
    out = [f"### {title}", "",
           head + " | infeasible | worst settling [s] (x limit) | worst final error [deg] | "
           "worst tip vibration [mm] | worst hunting [1/s] | worst recovery [s] |",
           "|---|---|" + ("---|" if with_peer else "") + "---|---|---|---|---|---|"]
    for r in rows:
        peer_cell = f" | {_ratio(peer_by.get(r['class']))}" if with_peer else ""
        out.append(f"| {r['class']} | {_ratio(r)}{peer_cell} | {r['infeasible']} | "
                   f"{f(r['worst_settling_s'], '.2f')} ({f(r['worst_settle_ratio'], '.2f')}) | "
                   f"{f(r['worst_final_error_deg'], '.3f')} | "
                   f"{f(r['worst_vibration_m'], '.1f', 1e3)} | "
                   f"{f(r['worst_hunting_per_s'], '.2f')} | {f(r['worst_recovery_s'], '.2f')} |")
    total = _total(rows)
    out += ["", f"{controller}: {_rate(total)}"]
    if with_peer:
        out.append(f"{peer}: {_rate(_total(peer_rows))}")
    return "\n".join(out)


def _total(rows: list[dict[str, Any]]) -> dict[str, Any]:
    feasible = sum(r["feasible"] for r in rows)
    passed = sum(r["passed"] for r in rows)
    return {"cases": sum(r["cases"] for r in rows), "feasible": feasible, "passed": passed,
            "infeasible": sum(r["infeasible"] for r in rows),
            "rate": passed / feasible if feasible else None}
