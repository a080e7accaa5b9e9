"""`auv-sync compare` (placeholder until its owner lands it)."""

import argparse

HELP = "compare (not built yet)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    pass


def run(args: argparse.Namespace) -> int:
    raise SystemExit("auv-sync compare: not built yet")
