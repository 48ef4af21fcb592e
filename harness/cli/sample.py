"""Write sampled encounters as TOML files, to read, edit and fly one by one.

Encounter i of seed S is the one `wellclear batch --seed S` flies as its encounter i (drawn
from SeedSequence(S, spawn_key=(i,))), written as OUT/rnd-S-i.toml; `wellclear run` flies a
file, `wellclear validate` checks an edited one. Each file ends with a stamp line, the sha256 of
the text above it, which tells a file sample wrote, unedited, from one a user wrote or edited.
A file of the same name already in DIR is never replaced: one holding exactly the text this
command would write is left as it is, one sample wrote (stamp intact) is replaced only with
--force, and one edited since or not sample's is refused even then, naming it (exit 2, before
any file is written). Nothing else in DIR is touched.
"""

from __future__ import annotations

import argparse
import hashlib
from pathlib import Path

from encounters import InputError, model_from_name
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
    parser.add_argument(
        "--force",
        action="store_true",
        help="replace files of those names that sample wrote (never edited ones)",
    )


def main(args: argparse.Namespace) -> int:
    check_n(args.n)
    if args.first < 0:
        raise argument_error("--first", f"must be >= 0, got {args.first}")
    check_seed(args.seed)
    model = model_from_name(args.model)  # a bad model file: before anything is written
    out: Path = args.out
    files = []
    for index in range(args.first, args.first + args.n):
        name, text = sample_file(args.seed, index, model)
        files.append((out / name, stamped(text)))
    todo = [(path, text) for path, text in files if _may_write(path, text, args.force)]
    prepare_out(out)
    for path, text in todo:
        write_atomic(path, text)
    kept = len(files) - len(todo)
    same = f" ({kept} already there, the same)" if kept else ""
    print(f"wrote {len(todo)} encounters to {out}{same}")
    return 0


STAMP = "# written by wellclear sample; sha256 of the text above: "


def stamped(text: str) -> str:
    """text and its stamp line."""
    return f"{text}{STAMP}{hashlib.sha256(text.encode('utf-8')).hexdigest()}\n"


def sample_wrote(text: str) -> bool:
    """Whether text is one sample wrote and nobody edited since (its stamp matches)."""
    body, sep, stamp = text.rpartition(STAMP)
    return bool(sep) and stamp.strip() == hashlib.sha256(body.encode("utf-8")).hexdigest()


def _may_write(path: Path, text: str, force: bool) -> bool:
    """False for a file that already holds text; refuses one it may not replace."""
    if not path.exists() and not path.is_symlink():
        return True
    try:
        have = path.read_text(encoding="utf-8")
    except (OSError, UnicodeError) as exc:
        raise InputError(
            str(path),
            "--out",
            f"exists and cannot be read ({exc}): sample never replaces it; choose another --out",
        ) from None
    if have == text:
        return False
    if not sample_wrote(have):
        raise InputError(
            str(path),
            "--out",
            "exists, edited since `wellclear sample` wrote it "
            "or not written by it: sample never replaces it; move it or choose "
            "another --out",
        )
    if not force:
        raise InputError(
            str(path),
            "--out",
            "exists, written by an earlier `wellclear sample` "
            "(another model or version): pass --force to replace it, or choose "
            "another --out",
        )
    return True
