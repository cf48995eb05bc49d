"""One exception family (issue 20 item 5): everything mjflex raises on purpose is a MjflexError,
each branch also the built-in a caller expects."""

import importlib
import inspect
import pkgutil

import pytest

import mjflex
from mjflex.errors import (
    ActionError,
    EngineError,
    MjflexError,
    OutputError,
    ParameterError,
    ScenarioError,
    SimulationError,
    StrokeError,
)

# control flow meant to pass ``except Exception``, by design outside: a batch's cancellation,
# SIGTERM raised as the KeyboardInterrupt it is handled as
ALLOWED_OUTSIDE = {"mjflex.rollout.RunCancelled", "mjflex._interrupt.Terminated"}


def _mjflex_exceptions() -> dict[str, type]:
    found = {}
    for info in pkgutil.walk_packages(mjflex.__path__, "mjflex."):
        if info.name.endswith("__main__"):
            continue
        module = importlib.import_module(info.name)
        for _, obj in inspect.getmembers(module, inspect.isclass):
            if (issubclass(obj, BaseException) and obj.__module__ == module.__name__
                    and not issubclass(obj, Warning)):
                found[f"{obj.__module__}.{obj.__qualname__}"] = obj
    return found


def test_every_exception_mjflex_defines_is_in_the_family():
    found = _mjflex_exceptions()
    assert len(found) >= 15  # the family and every module's own (params, cli, sweep, ...)
    outside = {name for name, cls in found.items() if not issubclass(cls, MjflexError)}
    assert outside == ALLOWED_OUTSIDE


@pytest.mark.parametrize(("cls", "builtin"), [
    (ParameterError, ValueError), (ActionError, ValueError), (ScenarioError, ValueError),
    (SimulationError, RuntimeError), (StrokeError, SimulationError), (OutputError, OSError),
    (EngineError, RuntimeError)])
def test_each_branch_is_also_the_builtin_a_caller_expects(cls, builtin):
    assert issubclass(cls, MjflexError) and issubclass(cls, builtin)


def test_the_modules_raise_the_family():
    from mjflex.params import ParamError, Params
    from mjflex.timeline import load_scenario

    with pytest.raises(ParamError) as exc:
        Params().replace(payload=-1.0)
    assert isinstance(exc.value, ParameterError) and "payload" in str(exc.value)
    with pytest.raises(ScenarioError):
        load_scenario("/nonexistent/scenario.toml")
    err = OutputError("cannot write 'x': no space left on device", code=1)
    assert str(err) == "cannot write 'x': no space left on device" and err.code == 1


def test_an_action_error_is_a_value_error_naming_the_shape():
    from mjflex.plants import MujocoPlant

    plant = MujocoPlant()
    plant.reset(0.6)
    with pytest.raises(ActionError, match="one number or 1"):
        plant.command([1e-4, 2e-4])
    with pytest.raises(ValueError, match="finite"):
        plant.command(float("nan"))
