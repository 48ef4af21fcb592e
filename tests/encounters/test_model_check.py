"""encounters.model_check: every shipped encounter model keeps the contract (determinism, the
global random state untouched, every sample valid, its record round-trips), and a model that
breaks any one of them is caught."""

from __future__ import annotations

import dataclasses
import itertools
import random
from typing import Any

import numpy as np
import pytest

from aircraft.data import AircraftData
from encounters import Encounter, InputError, RandomEncounterModel, RandomModelConfig
from encounters.model_check import check_model, model_from_record
from encounters.random_model import model_from_name, shipped_models


@pytest.mark.parametrize("name", ["default", *(m[0] for m in shipped_models())])
def test_every_shipped_model_keeps_the_contract(name: str) -> None:
    assert check_model(model_from_name(name)) == []


def test_the_shipped_models_include_both_kinds() -> None:
    # Guards the test above against a models folder it would pass by being empty.
    assert {kind for _, kind, _ in shipped_models()} == {"random", "mitll"}


class _Wrapped:
    """The default model with one thing changed by a subclass."""

    def __init__(self) -> None:
        self.inner = RandomEncounterModel()

    @property
    def name(self) -> str:
        return self.inner.name

    def sample(self, rng: np.random.Generator, *, encounter_id: str | None = None) -> Encounter:
        return self.inner.sample(rng, encounter_id=encounter_id)

    def to_dict(self) -> dict[str, Any]:
        return self.inner.to_dict()

    def check_aircraft(self, aircraft: AircraftData, source: str) -> None:
        self.inner.check_aircraft(aircraft, source)


class _Drifting(_Wrapped):
    """Draws a little from a counter of its own: not a function of the generator alone."""

    def __init__(self) -> None:
        super().__init__()
        self.calls = itertools.count()

    def sample(self, rng: np.random.Generator, *, encounter_id: str | None = None) -> Encounter:
        enc = super().sample(rng, encounter_id=encounter_id)
        return dataclasses.replace(enc, duration_s=enc.duration_s + next(self.calls) * 1e-3)


class _GlobalNumpy(_Wrapped):
    def sample(self, rng: np.random.Generator, *, encounter_id: str | None = None) -> Encounter:
        np.random.random()  # noqa: NPY002 - the fault under test
        return super().sample(rng, encounter_id=encounter_id)


class _GlobalRandom(_Wrapped):
    def sample(self, rng: np.random.Generator, *, encounter_id: str | None = None) -> Encounter:
        random.random()
        return super().sample(rng, encounter_id=encounter_id)


class _Constant(_Wrapped):
    def sample(self, rng: np.random.Generator, *, encounter_id: str | None = None) -> Encounter:
        return super().sample(np.random.default_rng(0), encounter_id=encounter_id)


class _Invalid(_Wrapped):
    """Its ownship starts below the ground."""

    def sample(self, rng: np.random.Generator, *, encounter_id: str | None = None) -> Encounter:
        enc = super().sample(rng, encounter_id=encounter_id)
        n, e, _ = enc.ownship.position_ned
        return dataclasses.replace(
            enc, ownship=dataclasses.replace(enc.ownship, position_ned=(n, e, 10.0))
        )


class _ForgetfulRecord(_Wrapped):
    """Samples with a setting its record leaves out."""

    def __init__(self) -> None:
        super().__init__()
        self.inner = RandomEncounterModel(RandomModelConfig(t_cpa_s=(40.0, 50.0)))

    def to_dict(self) -> dict[str, Any]:
        return RandomEncounterModel().to_dict()


class _NotJson(_Wrapped):
    def to_dict(self) -> dict[str, Any]:
        return {**super().to_dict(), "weight": float("nan")}


@pytest.mark.parametrize(
    ("model", "problem"),
    [
        (_Drifting(), "a second draw differs"),
        (_GlobalNumpy(), "global random state"),
        (_GlobalRandom(), "global random state"),
        (_Constant(), "gave the same encounter"),
        (_Invalid(), "does not validate"),
        (_ForgetfulRecord(), "the model rebuilt from to_dict samples another encounter"),
        (_NotJson(), "to_dict is not JSON"),
    ],
    ids=lambda v: type(v).__name__ if not isinstance(v, str) else "",
)
def test_a_model_breaking_the_contract_is_caught(model: _Wrapped, problem: str) -> None:
    problems = check_model(model)
    assert problems and all(isinstance(p, str) for p in problems)
    assert any(problem in p for p in problems), problems


def test_a_record_of_an_unknown_kind_or_without_settings_is_refused() -> None:
    with pytest.raises(InputError, match="unknown model kind 'wave'"):
        model_from_record({"model": "wave"})
    with pytest.raises(InputError, match="settings"):
        model_from_record({"model": "mitll"})


def test_a_record_whose_parameter_file_changed_is_refused() -> None:
    record = model_from_name("mitll").to_dict()
    with pytest.raises(InputError, match="sha256"):
        model_from_record({**record, "sha256": "0" * 64})
