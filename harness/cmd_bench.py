"""wellclear bench (not built yet)."""

from __future__ import annotations

import argparse

HELP = "bench (not built yet)"


def configure(parser: argparse.ArgumentParser) -> None:
    del parser


def main(args: argparse.Namespace) -> int:
    del args
    raise SystemExit("wellclear bench: not built yet")
