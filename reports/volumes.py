"""The volumes a batch was measured with (NMAC and well clear): its encounter files', its
model's, or encounters.types' defaults; where the manifest holds each, and the volumes in words."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from encounters.types import NMAC_VOLUME, WELL_CLEAR_VOLUME
from reports.rundir.manifest import Manifest
from reports.source_model import _model, _model_config, _model_field
from reports.tagging import Src, _at, _num, num, plain

# The default volumes (encounters.types) as (horizontal, vertical) half-sizes, metres: what the
# report and the figures draw an encounter without its own against.
NMAC_VOLUME_M = (NMAC_VOLUME.horizontal_m, NMAC_VOLUME.vertical_m)
WELL_CLEAR_VOLUME_M = (WELL_CLEAR_VOLUME.horizontal_m, WELL_CLEAR_VOLUME.vertical_m)


def _volume(entry: Any, default: tuple[float, float]) -> tuple[float, float]:
    if isinstance(entry, Mapping):
        h, v = _num(entry.get("horizontal_m")), _num(entry.get("vertical_m"))
        if h is not None and v is not None:
            return (h, v)
    return default


def volumes(manifest: Manifest) -> tuple[tuple[float, float], tuple[float, float]]:
    """(NMAC, well-clear) volumes (horizontal, vertical metres) the batch was measured with: its
    encounter files' (the first file's, when they differ), or a model's, else the defaults."""
    encounters = manifest.spec.source.encounters
    if encounters:
        first = encounters[0]
        return (
            _volume(first.get("nmac"), NMAC_VOLUME_M),
            _volume(first.get("well_clear"), WELL_CLEAR_VOLUME_M),
        )
    return (
        _volume(_model_field(manifest, "nmac"), NMAC_VOLUME_M),
        _volume(_model_field(manifest, "well_clear"), WELL_CLEAR_VOLUME_M),
    )


def _distinct_volumes(manifest: Manifest) -> int:
    encounters = manifest.spec.source.encounters
    return len({(str(e.get("nmac")), str(e.get("well_clear"))) for e in encounters})


def volume_source(manifest: Manifest, name: str) -> Src:
    """Where the batch's "nmac" or "well_clear" volume is held, as `volumes` reads it: the
    first encounter file's, the model's (its top or config), or encounters.types' default
    (source "constant": NMAC_VOLUME, WELL_CLEAR_VOLUME)."""
    encounters = manifest.spec.source.encounters
    if encounters:
        if isinstance(encounters[0].get(name), Mapping):
            return ("manifest", f"spec/source/encounters/0/{name}")
    elif isinstance(_model(manifest).get(name), Mapping):
        return ("manifest", f"spec/source/model/{name}")
    elif isinstance(_model_config(manifest).get(name), Mapping):
        return ("manifest", f"spec/source/model/config/{name}")
    return ("constant", "NMAC_VOLUME" if name == "nmac" else "WELL_CLEAR_VOLUME")


def volumes_text(manifest: Manifest) -> str:
    return plain(_volumes_text(manifest))


def _volumes_text(manifest: Manifest) -> str:
    (nh, nv), (wh, wv) = volumes(manifest)
    n, w = volume_source(manifest, "nmac"), volume_source(manifest, "well_clear")
    text = (
        f"NMAC: horizontal < {num(nh, _at(n, 'horizontal_m'))} m and vertical < "
        f"{num(nv, _at(n, 'vertical_m'))} m at once; well clear lost: horizontal < "
        f"{num(wh, _at(w, 'horizontal_m'))} m and vertical < {num(wv, _at(w, 'vertical_m'))} "
        "m at once"
    )
    if _distinct_volumes(manifest) > 1:
        text += " (the first encounter file's; the files differ: see the manifest)"
    return text
