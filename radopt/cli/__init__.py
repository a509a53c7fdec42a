"""Command-line interface: a thin layer over the library.

Every command prints a human-readable summary, or with --json one JSON object on stdout.
Errors print one line to stderr and exit with status 2 (bad input) or 1 (failure); an
interrupted run (Ctrl-C, SIGTERM) summarises what it did and exits 130 or 143.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

from radopt.cli.output import emit_json
from radopt.cli.parser import build_parser
from radopt.errors import InputError, RadoptError
from radopt.log import logger, route_warnings_to_logger
from radopt.signals import EXIT_SIGINT, EXIT_SIGTERM, Terminated, install_sigterm, restore_sigterm

__all__ = ["build_parser", "emit_json", "main"]


def _stdout_to_devnull() -> None:
    """Point stdout at /dev/null so the exit-time flush cannot fail again (Python docs,
    "Note on SIGPIPE")."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # stdout is not a real file (tests)
        pass
    finally:
        os.close(devnull)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; return the exit status."""

    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # argparse: --help (0) or a bad argument (2, one line printed)
        return exc.code if isinstance(exc.code, int) else 2
    previous = install_sigterm()  # SIGTERM takes SIGINT's path: summary, message, exit 143

    restore_stderr = route_warnings_to_logger()  # cvxpy / CasADi warnings: to the logger
    try:
        status = int(args.func(args))
        sys.stdout.flush()  # a reader that went away shows here, not at interpreter exit
        return status
    except InputError as exc:
        logger.error("radopt %s: bad input: %s", args.cmd, exc)
        sys.stderr.write(f"radopt: error: {exc}\n")
        return 2
    except BrokenPipeError:  # `radopt ... | head`: the reader has all it wanted
        _stdout_to_devnull()
        return 0
    except (RadoptError, ValueError, OSError) as exc:
        logger.error("radopt %s failed: %s", args.cmd, exc, exc_info=exc)
        sys.stderr.write(f"radopt: error: {exc}\n")
        return 1
    except KeyboardInterrupt as exc:
        term = isinstance(exc, Terminated)
        note = getattr(exc, "radopt_note", None)
        logger.warning("radopt %s interrupted by %s", args.cmd, "SIGTERM" if term else "SIGINT")
        sys.stderr.write(
            f"radopt: interrupted{' (SIGTERM)' if term else ''}{f'; {note}' if note else ''}\n"
        )
        return EXIT_SIGTERM if term else EXIT_SIGINT
    finally:
        restore_stderr()
        restore_sigterm(previous)
