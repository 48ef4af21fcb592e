"""A sweep directory's record of its grid: sweep.json (written by the sweep, read by its report).

The sweep directory holds manifest.json (kind "sweep"), sweep.json (the grid, its points, and
whether the unequipped runs are shared), configs/pNNN.toml, baseline/ and a run directory a
point (pNNN/); `harness.batch.sweep` writes it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from reports.rundir.errors import ManifestError

SWEEP = "sweep.json"


def read_sweep(out: str | Path) -> dict[str, Any]:
    """A sweep directory's sweep.json (ManifestError when it is unreadable)."""
    path = Path(out) / SWEEP
    try:
        value: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ManifestError(path, "json", f"unreadable: {exc}") from None
    return value
