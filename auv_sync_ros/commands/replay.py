"""`auv-sync replay` (placeholder until its owner lands it)."""

import argparse

HELP = "replay (not built yet)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    pass


def run(args: argparse.Namespace) -> int:
    raise SystemExit("auv-sync replay: not built yet")
