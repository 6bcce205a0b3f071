"""``weldpath`` entry point: builds the sub-command parsers and maps errors to exit codes.

Exit codes: 0 success, 1 a check failed (``weldpath check``), 2 bad input or parameters
(message on stderr, no traceback), 3 no collision-free path.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import logging
import os
import sys
from collections.abc import Sequence

from weldpath import __version__
from weldpath.errors import NoPathError, WeldpathError

#: Sub-commands in help order; each is ``weldpath.cli.cmd_<name>`` with ``register`` and ``run``.
COMMANDS: tuple[str, ...] = ("demo", "plan", "batch", "path", "check", "export", "grid",
                              "scene", "experiment")

EXIT_OK, EXIT_CHECK_FAILED, EXIT_INPUT, EXIT_NO_PATH = 0, 1, 2, 3


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse's own errors: exit 2 with usage
        self.print_usage(sys.stderr)
        self.exit(EXIT_INPUT, f"weldpath: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="weldpath",
        description="Collision-free path planning and weld sequencing for spot-welding robots.",
    )
    parser.add_argument("--version", action="version", version=f"weldpath {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0,
                        help="more log output (-v info, -vv debug)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        module = importlib.import_module(f"weldpath.cli.cmd_{name}")
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=[logging.WARNING, logging.INFO, logging.DEBUG][min(args.verbose, 2)],
        format="weldpath: %(levelname)s: %(message)s",
    )
    if not args.command:
        parser.print_help()
        return EXIT_INPUT
    try:
        return int(args.run(args) or 0)
    except NoPathError as exc:
        print(f"weldpath: no path: {exc}", file=sys.stderr)
        return EXIT_NO_PATH
    except WeldpathError as exc:
        print(f"weldpath: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("weldpath: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into `head` and closed: not an error of ours
        with contextlib.suppress(OSError):
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silence the flush at exit
        return 0


if __name__ == "__main__":
    sys.exit(main())
