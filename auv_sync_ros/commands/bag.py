"""`auv-sync bag` (placeholder until its owner lands it)."""

import argparse

HELP = "bag (not built yet)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    pass


def run(args: argparse.Namespace) -> int:
    raise SystemExit("auv-sync bag: not built yet")
