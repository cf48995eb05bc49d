"""mjflex's exceptions: one family under :class:`MjflexError`.

``except mjflex.MjflexError`` catches everything mjflex raises on purpose; each branch is also
the built-in exception a caller would expect:

- :class:`ParameterError` (a ``ValueError``): a parameter, an option, a model or a setting
  refused (:class:`mjflex.params.ParamError` and the CLI's usage errors are ones);
- :class:`ActionError` (a ``ValueError``): an action a plant or an environment cannot take;
- :class:`ScenarioError` (a ``ValueError``): a scenario file or timeline refused;
- :class:`SimulationError` (a ``RuntimeError``): a run that diverged or left its stroke
  (:class:`StrokeError`), raised by a plant's check;
- :class:`OutputError` (an ``OSError``): an output that cannot be written, with the exit status
  the CLI uses (``code``);
- :class:`EngineError` (a ``RuntimeError``): the compiled engine cannot run here.

Not in the family, on purpose: :class:`mjflex.rollout.RunCancelled` (a ``BaseException``: the
control flow of a cancelled batch must pass ``except Exception``) and warnings.
"""

from __future__ import annotations

__all__ = ["MjflexError", "ParameterError", "ActionError", "ScenarioError", "SimulationError",
           "StrokeError", "OutputError", "EngineError"]


class MjflexError(Exception):
    """Everything mjflex raises on purpose (module docstring)."""


class ParameterError(MjflexError, ValueError):
    """A parameter, an option, a model or a setting that cannot be used; the message names it
    and what is accepted."""


class ActionError(ParameterError):
    """An action (a spool command) of the wrong shape, type or value."""


class ScenarioError(ParameterError):
    """A scenario file or timeline that cannot run (the message names the key and the value)."""


class SimulationError(MjflexError, RuntimeError):
    """The simulation diverged or left its valid range; the message names the time and state."""


class StrokeError(SimulationError):
    """The cylinder left its stroke (no end stops)."""


class OutputError(MjflexError, OSError):
    """An output that cannot be written: a one-line message and the exit status (``code``: 2
    refused before running, 1 failed while writing)."""

    def __init__(self, message: str, code: int = 2) -> None:
        super().__init__(message)
        self.code = code

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class EngineError(MjflexError, RuntimeError):
    """The compiled engine cannot run on this MuJoCo (the message says why and what to do)."""
