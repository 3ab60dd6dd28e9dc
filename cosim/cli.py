"""The ``cosim`` command line."""

import argparse
import sys


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``cosim`` command."""
    parser = argparse.ArgumentParser(
        prog="cosim",
        description="Fluid–rigid co-simulation of tsunami bores hitting blocks (MPS + PyBullet).",
    )
    parser.add_subparsers(dest="command", metavar="COMMAND")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``cosim`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
