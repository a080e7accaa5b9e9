"""`auv-sync run` (placeholder until its owner lands it)."""

import argparse

HELP = "run (not built yet)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    pass


def run(args: argparse.Namespace) -> int:
    raise SystemExit("auv-sync run: not built yet")
