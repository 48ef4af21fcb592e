"""What a run directory's manifest records of its loop config for the report, which reads no
flight code: whether it is the loop's defaults, a shipped config (by name) or one of its own,
and the defaults it was written against (`reports.rundir.manifest.Manifest.config`)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any


def _json_like(value: Any) -> Any:
    """A value as manifest.json holds it (tuples as lists), to compare configs."""
    return json.loads(json.dumps(value))


def _agrees(stored: Any, reference: Any) -> bool:
    """Whether every setting a manifest stores has the reference's value (settings the loop
    gained since a stored config was written are not held against it)."""
    if isinstance(stored, Mapping):
        return isinstance(reference, Mapping) and all(
            k in reference and _agrees(v, reference[k]) for k, v in stored.items()
        )
    return bool(stored == reference)


def config_record(loop: Mapping[str, Any]) -> dict[str, Any]:
    """{"kind": "defaults" | "shipped" | "own", "name": a shipped config's name (else ""),
    "defaults": the loop's default config as a manifest holds it} for the loop config `loop`
    (as `LoopConfig.to_dict` gives it)."""
    from harness.flight.config import LoopConfig
    from harness.flight.configfile import load_loop_config, shipped_configs

    loop = _json_like(loop)
    defaults = _json_like(LoopConfig().to_dict())
    record = {"kind": "own", "name": "", "defaults": defaults}
    if _agrees(loop, defaults):
        record["kind"] = "defaults"
        return record
    for name in shipped_configs():
        if _agrees(loop, _json_like(load_loop_config(name).to_dict())):
            record.update(kind="shipped", name=name)
            return record
    return record
