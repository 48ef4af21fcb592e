"""The encounter model a manifest records (spec.source.model, the model's to_dict()), read field
by field: a field at its top or in its config, and where the manifest holds it."""

from __future__ import annotations

from typing import Any

from reports.rundir.manifest import Manifest
from reports.tagging import Src


def _model(manifest: Manifest) -> dict[str, Any]:
    return manifest.spec.source.model or {}


def _model_config(manifest: Manifest) -> dict[str, Any]:
    config = _model(manifest).get("config")
    return config if isinstance(config, dict) else {}


def _model_field(manifest: Manifest, key: str) -> Any:
    """A field of the model's to_dict(), at its top or in its config."""
    model = _model(manifest)
    return model[key] if key in model else _model_config(manifest).get(key)


def _model_src(manifest: Manifest, key: str) -> Src:
    """Where `_model_field` finds key: the model's top or its config."""
    top = key in _model(manifest)
    return ("manifest", f"spec/source/model/{'' if top else 'config/'}{key}")
