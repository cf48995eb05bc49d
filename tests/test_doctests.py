"""The public API's examples run (issue 20 item 7): each module's doctests."""

import doctest
import importlib

import pytest

MODULES = ["mjflex.rollout", "mjflex.plants.mujoco_plant", "mjflex.plants.analytic_plant",
           "mjflex.controllers.open_loop", "mjflex.controllers.backstepping",
           "mjflex.controllers.crane", "mjflex.controllers.config", "mjflex.simulate",
           "mjflex.robustness"]


@pytest.mark.parametrize("name", MODULES)
def test_the_examples_in_the_docstrings_run(name):
    module = importlib.import_module(name)
    flags = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
    result = doctest.testmod(module, optionflags=flags)
    assert result.attempted > 0, f"{name} has no examples"
    assert result.failed == 0
