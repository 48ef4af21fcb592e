"""What every encounter model must keep, checked on the model itself, and a model rebuilt from
the record it writes into a run's manifest.

`check_model(model)` samples encounters of a few seeds and indices and returns the problems
found (none: the model keeps the contract):

- determinism: the same seed and index give the same encounter, sampled again in another
  order, and different indices give different encounters;
- the global random state (`random` and numpy's legacy `np.random`) is left as it was: a batch
  seeds each encounter by its own generator alone;
- every sample validates (`encounters.validation.validate`, for the aircraft it names);
- the record round-trips: `to_dict` is JSON, and the model `model_from_record` builds from it
  writes the same record and samples the same encounters (what `wellclear export` rebuilds a
  batch's encounter from).
"""

from __future__ import annotations

import json
import random
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from encounters.errors import InputError
from encounters.random_model import EncounterModel, RandomEncounterModel, sample
from encounters.types import Encounter
from encounters.validation import validate

SEEDS = (0, 7)
INDICES = (0, 1, 2)


def model_from_record(record: Mapping[str, Any], source: str = "<model record>") -> EncounterModel:
    """The model whose `to_dict()` is record (a manifest's spec.source.model): "random" from its
    config, "mitll" from its settings and the parameter file they name, which must have the
    recorded sha256 (InputError naming what is missing or changed)."""
    kind = record.get("model")
    if kind == "random":
        from encounters.model_config import config_from_dict

        config = record.get("config")
        if not isinstance(config, dict):
            raise InputError(source, "config", "missing: the random model's settings")
        return RandomEncounterModel(config_from_dict(config, source))
    if kind == "mitll":
        from encounters.mitll.model import MitllEncounterModel
        from encounters.mitll.settings import settings_from_dict

        settings = record.get("settings")
        if not isinstance(settings, dict):
            raise InputError(source, "settings", "missing: the MIT LL model's settings")
        sha = record.get("sha256")
        return MitllEncounterModel(
            settings_from_dict(settings, source),
            source=source,
            expect_sha256=sha if isinstance(sha, str) else None,
        )
    raise InputError(source, "model", f"unknown model kind {kind!r} (known: random, mitll)")


def _global_state() -> tuple[object, object]:
    legacy = np.random.get_state()  # noqa: NPY002 - what it guards
    return random.getstate(), (legacy[0], legacy[1].tobytes(), *legacy[2:])  # type: ignore[index]


def check_model(
    model: EncounterModel, seeds: Sequence[int] = SEEDS, indices: Sequence[int] = INDICES
) -> list[str]:
    """The problems of `model` against the contract (the module docstring); [] when none."""
    problems: list[str] = []
    before = _global_state()
    first = {(s, i): sample(s, i, model) for s in seeds for i in indices}
    if _global_state() != before:
        problems.append("sampling changed the global random state (random or np.random)")
    again = {(s, i): sample(s, i, model) for s in reversed(seeds) for i in reversed(indices)}
    for key, enc in first.items():
        if again[key] != enc:
            problems.append(f"seed {key[0]} index {key[1]}: a second draw differs")
    distinct = {_without_id(e) for e in first.values()}
    if len(distinct) < len(first):
        problems.append("different seeds or indices gave the same encounter")
    for (s, i), enc in first.items():
        try:
            validate(enc, f"seed {s} index {i}")
        except InputError as exc:
            problems.append(f"seed {s} index {i}: does not validate: {exc}")
    problems += _record_problems(model, first)
    return problems


def _without_id(encounter: Encounter) -> Encounter:
    import dataclasses

    return dataclasses.replace(encounter, id="")


def _record_problems(
    model: EncounterModel, drawn: Mapping[tuple[int, int], Encounter]
) -> list[str]:
    record = model.to_dict()
    try:
        text = json.dumps(record, allow_nan=False, sort_keys=True)
    except (TypeError, ValueError) as exc:
        return [f"to_dict is not JSON: {exc}"]
    try:
        rebuilt = model_from_record(json.loads(text))
    except InputError as exc:
        return [f"the model cannot be rebuilt from to_dict: {exc}"]
    problems = []
    if json.dumps(rebuilt.to_dict(), allow_nan=False, sort_keys=True) != text:
        problems.append("the model rebuilt from to_dict writes another record")
    for (s, i), enc in drawn.items():
        if sample(s, i, rebuilt) != enc:
            problems.append(
                f"seed {s} index {i}: the model rebuilt from to_dict samples another encounter"
            )
    return problems
