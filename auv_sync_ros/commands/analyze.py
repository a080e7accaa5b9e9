"""`auv-sync analyze` (placeholder until its owner lands it)."""

import argparse

HELP = "analyze (not built yet)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    pass


def run(args: argparse.Namespace) -> int:
    raise SystemExit("auv-sync analyze: not built yet")
