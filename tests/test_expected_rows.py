"""The same seed gives the same rows as the stored expected ones.

`tests/data/expected_rows/` was written by `wellclear batch` before the harness was split into
its rooms (commit 225a2a9); the refactor keeps behaviour, so these rows must not move. Columns
that depend on the wall clock (`wall_*`, `latency_*`) are left out. Regenerate only on a
deliberate change of behaviour, with the two commands in `EXPECTED`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from harness.cli.main import main

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

DATA = Path(__file__).parent / "data" / "expected_rows"
# The library as it was when the rows were stored (files added later are not in them).
LIBRARY_NAMES = (
    "climbing-through",
    "crossing-left-135",
    "crossing-left-45",
    "crossing-left-90",
    "crossing-right-135",
    "crossing-right-45",
    "crossing-right-90",
    "descending-through",
    "head-on",
    "late-turn",
    "multi-intruder",
    "overtaken",
    "overtaking",
    "paper-three-intruders",
    "parallel-safe",
)
LIBRARY_DIR = Path(__file__).parents[1] / "encounters" / "library"
LIBRARY = [LIBRARY_DIR / f"{n}.toml" for n in LIBRARY_NAMES]

EXPECTED = {
    "batch-n50-seed7.csv": ["batch", "--n", "50", "--seed", "7"],
    "library-seed3.csv": ["batch", "--encounters", *map(str, LIBRARY), "--n", "15", "--seed", "3"],
}

# Flight is deterministic on one machine; the tolerance only absorbs text round-off of floats.
RTOL = 1e-9


def _read(path: Path) -> pd.DataFrame:
    df = pd.read_csv(path, keep_default_na=False, dtype=str)
    return df[[c for c in df.columns if not c.startswith(("wall_", "latency_"))]]


def _first_difference(got: pd.DataFrame, want: pd.DataFrame) -> str | None:
    if list(got.columns) != list(want.columns):
        return f"columns differ: {list(got.columns)} != {list(want.columns)}"
    if len(got) != len(want):
        return f"{len(got)} rows, expected {len(want)}"
    for col in want.columns:
        for i, (g, w) in enumerate(zip(got[col], want[col], strict=True)):
            if g == w:
                continue
            try:
                if np.isclose(float(g), float(w), rtol=RTOL, atol=0.0):
                    continue
            except ValueError:
                pass
            key = f"{want['encounter_id'][i]}/{want['equipage'][i]}"
            return f"row {i} ({key}) column {col!r}: got {g!r}, expected {w!r}"
    return None


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_same_seed_same_rows_as_stored(name: str, tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert main([*EXPECTED[name], "--out", str(out), "--no-progress"]) == 0
    diff = _first_difference(_read(out / "encounters.csv"), _read(DATA / name))
    assert diff is None, diff
