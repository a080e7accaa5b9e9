"""`auv-sync simulate` (placeholder until its owner lands it)."""

import argparse

HELP = "simulate (not built yet)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    pass


def run(args: argparse.Namespace) -> int:
    raise SystemExit("auv-sync simulate: not built yet")
