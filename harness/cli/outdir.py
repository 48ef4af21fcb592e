"""What a command may write over in its --out folder (docs/overwrite-and-import.md).

run, batch and sweep each own their folder: it must be new, empty, or one the same kind of
command wrote (its manifest.json says so). A folder wellclear did not write is refused, naming
the file the command would replace (or the first thing it holds); one the same command wrote
is replaced only with --force (continued with --resume, for batch and sweep); one another
command wrote is never replaced. All of it is decided before anything is written or flown.
"""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from pathlib import Path

from encounters.errors import InputError
from harness.cli.common import argument_error, run_dir_error
from reports.rundir.cleanup import clean
from reports.rundir.errors import RunDirError
from reports.rundir.files import (
    COMMITS,
    LOCK,
    MANIFEST,
    OBJECT_LOCK,
    PARTS,
    TMP_PREFIX,
    TRACKS,
    Location,
)
from reports.rundir.locks import claim
from reports.rundir.manifest import written_by

# What each command writes at the top of its folder (besides the bookkeeping below).
RUN_FILES = (
    "manifest.json",
    "summary.json",
    "trajectory.csv",
    "encounter.png",
    "separation.png",
    "encounter.html",
)
BATCH_FILES = ("manifest.json", "encounters.csv", "summary.json", "summary.csv", "report.html")
SWEEP_FILES = ("manifest.json", "sweep.json", "sweep.csv", "sweep.html")
FILES = {"run": RUN_FILES, "batch": BATCH_FILES, "sweep": SWEEP_FILES}
# The run directory's own bookkeeping (rundir): a lock, and a batch's stores (a batch refuses
# parts without a manifest itself).
BOOKKEEPING = (LOCK, OBJECT_LOCK, PARTS, TRACKS, COMMITS)


def check_out(where: Location, kind: str, force: bool = False, resume: bool = False) -> bool:
    """Refuse (InputError, one line) an --out the `kind` command may not write as asked; True
    when it holds an earlier output of the same command that --force replaces."""
    if force and resume:
        raise argument_error(
            "--force", "replaces the earlier output, --resume continues it: pass one of them"
        )
    try:
        writer = written_by(where)
    except RunDirError as exc:  # a manifest.json that cannot be read
        raise run_dir_error(exc) from None
    if writer is None:
        _refuse_unknown(where, kind, resume)
        return False
    if writer != kind:
        raise InputError(
            where.child(MANIFEST),
            "--out",
            f"holds the output of "
            f"`wellclear {writer}`, which `wellclear {kind}` never replaces; "
            "choose another --out",
        )
    if resume or force:
        return force
    what = {"run": "an earlier `wellclear run`", "batch": "a batch", "sweep": "a sweep"}[kind]
    cont = "" if kind == "run" else "--resume to continue it, "
    raise InputError(
        where.child(MANIFEST),
        "--out",
        f"the directory already holds "
        f"{what}; pass {cont}--force to replace it, or choose another "
        "--out",
    )


def _refuse_unknown(where: Location, kind: str, resume: bool) -> None:
    """A folder without a manifest: new or empty (bookkeeping aside), else not ours."""
    if where.remote:
        held = [name for name in FILES[kind] if where.exists(name)]
        exists = True
    else:
        root = where.local()
        exists = root.is_dir()
        held = sorted(p.name for p in root.iterdir() if not _ours(p)) if exists else []
    if resume:
        problem = (
            "holds no batch to resume (no manifest.json)"
            if exists
            else "no such directory: nothing to resume"
        )
        raise InputError(
            str(where),
            "--resume",
            f"{problem}; drop --resume to start a new {kind}, or name the directory it wrote",
        )
    if not held:
        return
    replaced = [name for name in held if name in FILES[kind]]
    name = (replaced or held)[0]
    would = f", which `wellclear {kind}` would replace" if replaced else ""
    raise InputError(
        where.child(name),
        "--out",
        f"the folder holds files wellclear did not write "
        f"(no manifest.json){would}; choose a new or empty --out",
    )


def _ours(path: Path) -> bool:
    """The bookkeeping a refused or killed command may have left (empty stores only)."""
    if path.name.startswith(TMP_PREFIX) or path.name in (LOCK, OBJECT_LOCK):
        return True
    return path.name in BOOKKEEPING and path.is_dir() and not any(path.iterdir())


def replace_batch(where: Location, command: str) -> None:
    """Delete an earlier batch's files (under its lock; --force): the manifest first, so that
    a folder left half-deleted is one no command resumes; a user's other files stay."""
    try:
        with claim(where, "batch", command):
            _delete(where, (MANIFEST, *BATCH_FILES[1:]), (COMMITS, PARTS, TRACKS))
    except RunDirError as exc:
        raise run_dir_error(exc) from None


def replace_sweep(root: Path, command: str) -> None:
    """Delete an earlier sweep's files (under its lock; --force): its manifest, grid, configs,
    report, and the batch folders of its points and baseline."""
    try:
        with claim(root, "sweep", command):
            _delete(Location.of(root), SWEEP_FILES, ())
            configs = root / "configs"
            for child in sorted(root.iterdir()):
                if child.is_dir() and written_by(child) == "batch":
                    clean(child)
                    (child / MANIFEST).unlink()
                    shutil.rmtree(child)
            if configs.is_dir():
                for config in configs.glob("*.toml"):
                    config.unlink()
                if not any(configs.iterdir()):
                    configs.rmdir()
    except RunDirError as exc:
        raise run_dir_error(exc) from None


def _delete(where: Location, files: Sequence[str], folders: Sequence[str]) -> None:
    for name in files:
        if where.remote:
            where.delete(name)
        else:
            (where.local() / name).unlink(missing_ok=True)
    for folder in folders:
        if where.remote:
            for name in where.listing(folder):
                where.delete(folder, name)
        elif (where.local() / folder).is_dir():
            shutil.rmtree(where.local() / folder)
