"""``weldpath`` entry point: builds the sub-command parsers and maps errors to exit codes.

Exit codes: 0 success, 1 a check failed (``weldpath check``), 2 bad input or parameters
(message on stderr, no traceback), 3 no collision-free path.
"""

# ruff: noqa: E402  (the SIGINT handler is installed before the imports, see below)
from __future__ import annotations

import os as _os
import signal as _signal


def _early_exit(signum: int, frame: object) -> None:
    """Ctrl-C while the CLI is still starting: one line, exit 130 (nothing to clean up)."""
    _os.write(2, b"weldpath: interrupted\n")
    _os._exit(130)


if __name__ == "__main__":  # python -m weldpath.cli.main: covers the imports below too
    _signal.signal(_signal.SIGINT, _early_exit)

import argparse
import atexit
import contextlib
import functools
import importlib
import logging
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import Any, NoReturn

from weldpath.errors import NoPathError, PlanVerificationError, WeldpathError
from weldpath.inputs.ids import terminal
from weldpath.util.kernel_cache import prepare_kernel_cache
from weldpath.util.version import __version__

#: Sub-commands in help order; each is ``weldpath.cli.cmd_<name>`` with ``register`` and ``run``.
COMMANDS: tuple[str, ...] = (
    "demo",
    "plan",
    "batch",
    "path",
    "check",
    "export",
    "grid",
    "scene",
    "gun",
    "robot",
    "experiment",
)

EXIT_OK, EXIT_CHECK_FAILED, EXIT_INPUT, EXIT_NO_PATH = 0, 1, 2, 3


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # argparse's own errors: exit 2 with usage
        self.print_usage(sys.stderr)
        self.exit(EXIT_INPUT, f"weldpath: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="weldpath",
        description="Collision-free path planning and weld sequencing for spot-welding robots.",
    )
    parser.add_argument("--version", action="version", version=f"weldpath {__version__}")
    parser.add_argument(
        "-v", "--verbose", action="count", default=0, help="more log output (-v info, -vv debug)"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        module = importlib.import_module(f"weldpath.cli.cmd_{name}")
        module.register(sub)
    return parser


@functools.cache
def _parser() -> argparse.ArgumentParser:
    """The parser, built once per process: building it (600 arguments, their help strings
    looked up in gettext's catalogues) costs about 8 ms, more than a failing command's run,
    and ``main`` is called many times in one process by tests and callers of the library.
    Parsing leaves the parser as it was."""
    return build_parser()


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; returns the exit code. Ctrl-C at any moment: one line on stderr and
    exit 130 (:func:`_interruptible`)."""
    with _interruptible() as interrupted:
        try:
            with _exit_on_sigint():  # some libraries swallow KeyboardInterrupt on import
                parser = _parser()
            try:
                args = parser.parse_args(argv)
            except SystemExit as exc:  # --help, --version, or a usage error (exit 2)
                return exc.code if isinstance(exc.code, int) else EXIT_INPUT
            logging.basicConfig(
                level=[logging.WARNING, logging.INFO, logging.DEBUG][min(args.verbose, 2)],
                format="weldpath: %(levelname)s: %(message)s",
            )
            for handler in logging.getLogger().handlers:  # no escape sequence reaches a tty
                if not isinstance(handler.formatter, _SafeFormatter):
                    handler.setFormatter(_SafeFormatter(handler.formatter))
            if not args.command:
                parser.print_help()
                return EXIT_INPUT
            prepare_kernel_cache()  # no stale kernels; the shipped ones where Numba looks
            code = int(args.run(args) or 0)
            # a library that swallowed KeyboardInterrupt let the run finish: still Ctrl-C
            return _report_interrupt() if interrupted() else code
        except NoPathError as exc:
            print(f"weldpath: no path: {terminal(str(exc))}", file=sys.stderr)
            return EXIT_NO_PATH
        except PlanVerificationError as exc:
            print(f"weldpath: error: {terminal(str(exc))}", file=sys.stderr)
            return EXIT_CHECK_FAILED
        except WeldpathError as exc:
            print(f"weldpath: error: {terminal(str(exc))}", file=sys.stderr)
            return EXIT_INPUT
        except KeyboardInterrupt:
            return _report_interrupt()
        except BrokenPipeError:  # output piped into `head` and closed: not an error of ours
            with contextlib.suppress(OSError):
                sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silence the flush at exit
            return 0
        except Exception:
            # An interruption can surface as another exception (a broken process pool, a
            # Numba error wrapping KeyboardInterrupt): after Ctrl-C it is still Ctrl-C.
            if interrupted():
                return _report_interrupt()
            raise
    return EXIT_INTERRUPTED  # (not reached: the block returns)


EXIT_INTERRUPTED = 130


class _SafeFormatter(logging.Formatter):
    """A log formatter whose lines carry no control characters (an id or a file name with an
    escape sequence or a carriage return is shown escaped: weldpath.inputs.ids.terminal)."""

    def __init__(self, inner: logging.Formatter | None) -> None:
        super().__init__()
        self.inner = inner or logging.Formatter()

    def format(self, record: logging.LogRecord) -> str:
        return terminal(self.inner.format(record))


def _report_interrupt() -> int:
    with contextlib.suppress(Exception):
        print("weldpath: interrupted", file=sys.stderr)
        sys.stderr.flush()
    return EXIT_INTERRUPTED


@contextlib.contextmanager
def _exit_on_sigint() -> Iterator[None]:
    """While the sub-commands are imported, Ctrl-C exits at once (130, one line): there is
    nothing to clean up yet, and imported libraries (trimesh) catch BaseException."""
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    ):
        yield
        return
    old = signal.signal(signal.SIGINT, _early_exit)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


@contextlib.contextmanager
def _interruptible() -> Iterator[Callable[[], bool]]:
    """SIGINT raises KeyboardInterrupt (so pools are stopped, finished legs cached and staged
    outputs discarded on the way out) and is remembered, also when a library swallows it (the
    run then still ends with 130); every write on the way is atomic, so a second Ctrl-C during
    the cleanup leaves nothing half-written either. Only in the main thread with Python's default
    handler in place (so an embedding application keeps its own)."""
    state = {"hits": 0}
    if threading.current_thread() is not threading.main_thread() or signal.getsignal(
        signal.SIGINT
    ) not in (signal.default_int_handler, _early_exit):
        yield lambda: False
        return

    def handler(signum: int, frame: Any) -> None:
        state["hits"] += 1
        raise KeyboardInterrupt

    def unraisable(info: Any) -> None:
        # KeyboardInterrupt raised inside a C callback (Numba's object cache, ctypes) cannot
        # propagate: Python would print it and go on. Deliver it again, in Python code.
        if isinstance(info.exc_value, KeyboardInterrupt):
            import _thread

            # (from another thread: raised here, inside the hook, it would be lost again)
            threading.Timer(0.01, _thread.interrupt_main).start()
            return
        old_hook(info)

    old_hook = sys.unraisablehook
    signal.signal(signal.SIGINT, handler)
    sys.unraisablehook = unraisable
    try:
        yield lambda: state["hits"] > 0
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
        sys.unraisablehook = old_hook


def cli() -> None:
    """The ``weldpath`` executable: :func:`main`, then exit with its code. Once the run is over
    a late Ctrl-C changes nothing (its outputs are complete), so it is ignored while Python
    shuts down rather than turned into a traceback."""
    code = main()
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    if code == EXIT_INTERRUPTED:
        _forget_unhandled_interrupt()
        # Ctrl-C inside a library's C call can leave an object half made (seen: llvmlite's
        # ObjectRef while Numba loads a kernel); its finaliser then fails at shutdown and Python
        # prints "Exception ignored ... Traceback" after our one line. Nothing is left to report.
        sys.unraisablehook = _ignore_unraisable
        cluster = sys.modules.get("weldpath.distributed.cluster")
        if getattr(cluster, "interrupted", False):
            # a Dask cluster was ended at Ctrl-C: its workers are gone and every output is
            # written; tearing down its scheduler, loops and the interpreter takes seconds
            with contextlib.suppress(Exception):
                import multiprocessing.util

                # multiprocessing's own exit step for its semaphores (else its resource
                # tracker warns of "leaked semaphore objects" after our one line)
                getattr(multiprocessing.util, "_run_finalizers", lambda _: None)(0)
            with contextlib.suppress(Exception):
                sys.stdout.flush()
                sys.stderr.flush()
            os._exit(code)
    _exit_without_teardown(code)


def _exit_without_teardown(code: int) -> NoReturn:
    """End the process as Python's exit would, minus the teardown of its modules.

    Non-daemon threads are joined and every ``atexit`` handler runs (multiprocessing's
    finalisers, logging's flush, a coverage tool's save), then the process ends. Tearing down
    the 1,600 modules a plan has imported (Numba's kernels, SciPy, trimesh) takes 0.2-0.4 s
    on a quiet machine and seconds under load, after every output is written and closed: a
    Ctrl-C would wait for it, and so would every command. Where this Python lacks the two
    hooks, or a profiler or coverage tool watches (they write their data after the program
    returns, not at exit), the ordinary exit."""
    join_threads = getattr(threading, "_shutdown", None)
    run_handlers = getattr(atexit, "_run_exitfuncs", None)
    if not (callable(join_threads) and callable(run_handlers)) or _observed():
        sys.exit(code)
    join_threads()
    run_handlers()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    os._exit(code)


def _observed() -> bool:
    """Whether a tracer or profiler watches this process (``python -m cProfile``, ``coverage
    run``: sys.settrace / setprofile, or sys.monitoring from Python 3.12)."""
    if sys.gettrace() is not None or sys.getprofile() is not None:
        return True
    monitoring = getattr(sys, "monitoring", None)
    return monitoring is not None and any(
        monitoring.get_tool(tool) is not None for tool in range(6)
    )


def _forget_unhandled_interrupt() -> None:
    """Exit with 130, not by SIGINT, after an interruption that weldpath handled.

    CPython remembers a KeyboardInterrupt that escaped code run through ``PyRun_String`` (as
    Cython-built modules do while they are imported: a Ctrl-C during ``import distributed``)
    and then ends the process by SIGINT at exit, whatever ``sys.exit`` said. Each such call
    first clears that flag, so one harmless call does."""
    with contextlib.suppress(Exception):
        import ctypes

        run = ctypes.pythonapi.PyRun_StringFlags
        run.restype = ctypes.py_object
        run.argtypes = [
            ctypes.c_char_p,
            ctypes.c_int,
            ctypes.py_object,
            ctypes.py_object,
            ctypes.c_void_p,
        ]
        run(b"0", 258, {}, {}, None)  # 258: Py_eval_input


def _ignore_unraisable(unraisable: Any) -> None:
    """``sys.unraisablehook`` after an interruption: finaliser errors are not reported."""


if __name__ == "__main__":
    cli()
