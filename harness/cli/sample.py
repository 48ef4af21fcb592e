"""Write sampled encounters as TOML files, to read, edit and fly one by one.

Encounter i of seed S is the one `wellclear batch --seed S` flies as its encounter i (drawn
from SeedSequence(S, spawn_key=(i,))), written as OUT/rnd-S-i.toml; `wellclear run` flies a
file, `wellclear validate` checks an edited one. Files of those names already in DIR are
replaced; nothing else in DIR is touched.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from encounters import model_from_name
from encounters.random_model import sample_file
from harness.cli.common import argument_error, check_n, check_seed, prepare_out
from reports.rundir.files import write_atomic

HELP = "write sampled encounters as TOML files (encounter i of seed S as DIR/rnd-S-i.toml)"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--n", type=int, required=True, help="how many encounters")
    parser.add_argument("--seed", type=int, required=True, help="the batch seed")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    parser.add_argument("--first", type=int, default=0, help="index of the first (default 0)")
    parser.add_argument(
        "--model",
        default="default",
        help="encounter model: a name (default, mitll: see wellclear models) or a settings TOML",
    )


def main(args: argparse.Namespace) -> int:
    check_n(args.n)
    if args.first < 0:
        raise argument_error("--first", f"must be >= 0, got {args.first}")
    check_seed(args.seed)
    model = model_from_name(args.model)  # a bad model file: before anything is written
    prepare_out(args.out)
    for index in range(args.first, args.first + args.n):
        name, text = sample_file(args.seed, index, model)
        write_atomic(args.out / name, text)
    print(f"wrote {args.n} encounters to {args.out}")
    return 0
