"""The parameter files shipped in data/ (with their BSD 2-Clause LICENSE and distribution
statement) and the models read from them."""

from __future__ import annotations

import functools
from pathlib import Path

from encounters.errors import InputError
from encounters.mitll.sampler import BayesNetModel, load

DATA_DIR = Path(__file__).resolve().parent / "data"
# The standard intruder model of DAA studies, and the one whose altitude layers reach down
# to 50 ft AGL, where small UAS fly.
STANDARD_MODEL = "uncor_1200code_v2p1"
LOW_ALTITUDE_MODEL = "uncor_1200only_fwse_v1p2"


def vendored_models() -> tuple[str, ...]:
    """Names of the parameter files shipped with the package (without .txt)."""
    return tuple(sorted(p.stem for p in DATA_DIR.glob("*.txt")))


def vendored_path(name: str) -> Path:
    """The shipped parameter file of a name (with or without .txt)."""
    stem = name[:-4] if name.endswith(".txt") else name
    if stem not in vendored_models():
        raise InputError(
            name,
            "model",
            "not a shipped MIT LL model (shipped: " + ", ".join(vendored_models()) + ")",
        )
    return DATA_DIR / f"{stem}.txt"


def vendored_descriptions() -> dict[str, str]:
    """What each shipped file models, from data/README.md's table (name without .txt)."""
    out = {}
    for line in (DATA_DIR / "README.md").read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 2 and cells[0].endswith(".txt"):
            out[cells[0][:-4]] = cells[1]
    return out


@functools.cache
def vendored(name: str = STANDARD_MODEL) -> BayesNetModel:
    """A shipped model, read once per process (models are not changed by sampling)."""
    return load(vendored_path(name))
