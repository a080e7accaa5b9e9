"""`auv-sync launch` (placeholder until its owner lands it)."""

import argparse

HELP = "launch (not built yet)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    pass


def run(args: argparse.Namespace) -> int:
    raise SystemExit("auv-sync launch: not built yet")
