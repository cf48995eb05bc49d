"""Controllers: the open-loop valve step; one small :class:`Controller` interface."""

from mjflex.controllers.base import Controller, Setup
from mjflex.controllers.open_loop import OpenLoopStep, default_step_spool

__all__ = ["Controller", "Setup", "OpenLoopStep", "default_step_spool"]
