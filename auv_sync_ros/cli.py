"""The ``auv-sync`` command line.

Each subcommand lives in :mod:`auv_sync_ros.commands` as a module with ``NAME``, ``HELP``,
``add_arguments(parser)`` and ``run(args) -> int``. Expected failures (:class:`AuvSyncError`)
become one line on stderr and exit code 2; SIGINT (Ctrl-C, ``kill -INT``) exits 130 and SIGTERM 143,
after the same clean stop (:func:`install_stop_handlers`).
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
from collections.abc import Sequence

from auv_sync_ros import __version__
from auv_sync_ros.errors import EXIT_USAGE, AuvSyncError

# Order is the order of ``auv-sync --help``.
COMMANDS = (
    "run",
    "simulate",
    "compare",
    "launch",
    "replay",
    "analyze",
    "bag",
    "bench",
    "campaign",
    "node",
    "ctl",
)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="auv-sync",
        description="OSM-ADP master-slave synchronization of two AUVs: simulate, run the ROS 2 graph, "
        "record, replay and analyse.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMANDS:
        module = importlib.import_module(f"auv_sync_ros.commands.{name}")
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


class Stopped(KeyboardInterrupt):
    """SIGTERM, raised where a KeyboardInterrupt would be: every command's Ctrl-C path stops it cleanly."""

    signum = signal.SIGTERM


def _on_sigterm(signum: int, frame: object) -> None:
    raise Stopped


def install_stop_handlers() -> None:
    """SIGINT raises KeyboardInterrupt and SIGTERM :class:`Stopped`, whatever the process inherited.

    Python installs its KeyboardInterrupt handler only if SIGINT was not ignored at start, and a
    shell starts background jobs (``cmd &`` in a script) with SIGINT ignored: without this, ``kill
    -INT`` did nothing there. Set explicitly, the handler also means children no longer inherit the
    ignore across exec (a caught signal is reset to its default there; an ignored one is kept).
    """
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, _on_sigterm)


def main(argv: Sequence[str] | None = None) -> int:
    # Ctrl-C is answered the same way at any moment, including while the subcommands import.
    install_stop_handlers()
    command = "auv-sync"
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        command = f"auv-sync {args.command}"
        return int(args._run(args))
    except AuvSyncError as exc:
        print(f"{command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt as exc:
        print(f"{command}: interrupted", file=sys.stderr)
        return 128 + int(getattr(exc, "signum", signal.SIGINT))


if __name__ == "__main__":
    sys.exit(main())
