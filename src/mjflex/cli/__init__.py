"""The ``mjflex`` command.

Angles in degrees at this edge, SI units everywhere behind it. Bad input exits with status 2 and
one line naming the offending value, never a traceback; a run that diverged or an output that
failed while being written (disk full, a closed pipe) exits 1, Ctrl-C exits 130 and SIGTERM 143
(handled alike: a sweep keeps its finished points for ``--resume``, workers are ended, locks and
temporaries removed), each with one line. Every output goes through
:mod:`mjflex.outputs` (whole files or nothing, ``-`` for stdout, two outputs on one path
refused); warnings (Python's and MuJoCo's) are captured and reported in the run's output.

The package: this module is :func:`main` (exit statuses, signals, the warning capture around a
command); :mod:`~mjflex.cli.parser` the parser and the options several subcommands share;
:mod:`~mjflex.cli.common` the helpers they share (the exceptions, outputs, parameters, scenario
file and run spec); one module per family of subcommands: :mod:`~mjflex.cli.run` (``simulate``,
``bench``), :mod:`~mjflex.cli.study` (``sweep``, ``robustness``, ``reproduce``) and
:mod:`~mjflex.cli.info` (``params``, ``modes``, ``model``). The ``--controller`` and
``--plant`` choices are the registries' (:mod:`mjflex.registry`).

Start-up stays light: ``--help``, ``--version``, ``params`` and argument errors answer without the
numerical stack (numpy, scipy, MuJoCo, numba, rerun, matplotlib); each subcommand imports what
it uses when it runs (``tests/test_startup.py``, ``benchmarks/bench_startup.py``).
"""

from __future__ import annotations

import gc
import os
import sys
from collections.abc import Sequence

from mjflex import _interrupt, outputs
from mjflex.cli.common import WARNINGS, Interrupted, UsageError
from mjflex.cli.info import parameter_rows
from mjflex.cli.parser import build_parser, join_negative_values, parse
from mjflex.errors import ParameterError
from mjflex.params import ParamError

__all__ = ["main", "UsageError", "Interrupted", "build_parser", "parameter_rows",
           "single_threaded_blas", "BLAS_THREADS"]


def _stdout_closed() -> None:
    """The reader of stdout went away (``| head``): send what is still buffered, and anything
    the interpreter flushes at exit, to devnull (Python's documented recipe for SIGPIPE)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # stdout is not a file (tests capture it)
        pass


def _say(text: str) -> None:
    try:
        print(text, file=sys.stderr)
    except (OSError, ValueError):  # stderr is gone too: nothing left to tell
        pass


BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def single_threaded_blas() -> None:
    """One BLAS thread for this process unless the environment says otherwise (set before numpy
    loads, and inherited by process-pool workers). mjflex's matrices are 4x4 to 40x40, for which
    BLAS threads only cost: after each call OpenBLAS's workers spin for a while, and a sweep's
    rollout on the other core ran 1.3-1.6x slower beside them (`benchmarks/bench_engine.py`)."""
    for name in BLAS_THREADS:
        os.environ.setdefault(name, "1")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mjflex`` console script; returns the exit status.

    Exit status: 0 done, 1 the run diverged or an output failed while being written (disk
    full, stdout closed), 2 bad input refused before running, 130 interrupted (Ctrl-C), 143
    terminated (SIGTERM, handled as Ctrl-C is); every failure is one line on stderr, never a
    traceback.
    """
    exiting = argv is None  # the console script: the process ends when this returns
    if exiting:  # SIGINT and SIGTERM through one handler; a Ctrl-C swallowed by a callback
        _interrupt.install()  # from C is raised again (mjflex._interrupt)
        single_threaded_blas()
        # no subcommand renders with MuJoCo: its GL backend (glfw, ~0.07 s of a run's start-up)
        # is not loaded, unless the environment picks one
        os.environ.setdefault("MUJOCO_GL", "disable")
    parser = build_parser()
    argv = join_negative_values(list(sys.argv[1:] if argv is None else argv))
    try:
        args = parse(parser, argv)
        if args.command is None:
            parser.print_help()
            return 2
        with WARNINGS:
            if args.command != "params":
                WARNINGS.install_mujoco_sink()
            code = parser.runners[args.command](args)
            left = WARNINGS.leftover()
        if left and not getattr(args, "quiet", False):
            _say(f"mjflex: note: {len(left)} warning(s) captured: {'; '.join(left)}")
        sys.stdout.flush()
        return code
    except (ParameterError, ParamError) as exc:  # UsageError is a ParameterError
        _say(f"mjflex: error: {exc}")
        return 2
    except outputs.OutputError as exc:
        _say(f"mjflex: error: {exc}")
        return exc.code
    except BrokenPipeError:
        _stdout_closed()
        _say("mjflex: error: cannot write stdout: the reader closed the pipe")
        return 1
    except OSError as exc:
        import errno

        if exc.filename is None and exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG,
                                                  errno.EIO):
            # stdout on a full disk or a device that refuses writes (> /dev/full)
            _stdout_closed()
            _say(f"mjflex: error: cannot write stdout: {exc.strerror.lower()}")
            return 1
        raise
    except Interrupted as exc:  # Ctrl-C or SIGTERM: 130 or 143 (mjflex._interrupt)
        status = _interrupt.exit_status(exc)
        _say(f"mjflex: {_interrupt.signal_word(status)}: {exc}")
        return status
    except KeyboardInterrupt as exc:
        status = _interrupt.exit_status(exc)
        _say(f"mjflex: {_interrupt.signal_word(status)}")
        return status
    finally:
        if exiting:
            # Exempt everything alive from the collections of interpreter shutdown: with numba,
            # MuJoCo and scipy loaded they scan ~10^5 objects several times (0.1-0.2 s) to free
            # memory the OS takes back anyway. atexit handlers and reference-count finalizers run.
            gc.freeze()
