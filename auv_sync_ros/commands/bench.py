"""`auv-sync bench` (placeholder until its owner lands it)."""

import argparse

HELP = "bench (not built yet)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    pass


def run(args: argparse.Namespace) -> int:
    raise SystemExit("auv-sync bench: not built yet")
