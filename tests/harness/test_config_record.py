"""The writer names its loop config for the report (`Manifest.config`), which reads no flight
code: the defaults, a shipped config by name, or one of its own."""

from __future__ import annotations

import json
from typing import Any

from harness.flight.config import LoopConfig
from harness.flight.config_record import config_record
from harness.flight.configfile import load_loop_config, shipped_configs


def _stored(config: LoopConfig) -> dict[str, Any]:
    value: dict[str, Any] = json.loads(json.dumps(config.to_dict()))  # as manifest.json holds it
    return value


def test_the_defaults_are_named_and_recorded() -> None:
    record = config_record(_stored(LoopConfig()))
    assert record["kind"] == "defaults" and record["name"] == ""
    assert record["defaults"] == _stored(LoopConfig())
    older = _stored(LoopConfig())  # written before the loop gained a setting
    del older["threat_hold_s"]
    assert config_record(older)["kind"] == "defaults"


def test_each_shipped_config_is_named_and_a_changed_one_is_its_own() -> None:
    named = []
    for name in shipped_configs():
        loop = _stored(load_loop_config(name))
        if loop == _stored(LoopConfig()):  # a shipped file of the defaults is named as them
            assert config_record(loop)["kind"] == "defaults"
            continue
        assert config_record(loop) == {
            "kind": "shipped",
            "name": name,
            "defaults": _stored(LoopConfig()),
        }
        named.append(name)
    assert "noisy-adsb" in named
    own = _stored(load_loop_config("noisy-adsb"))
    own["surveillance"]["latency_s"] = 0.25
    assert config_record(own)["kind"] == "own"
    tuned = _stored(LoopConfig())
    tuned["planner"]["k1"] = 5.0
    assert config_record(tuned) == {"kind": "own", "name": "", "defaults": _stored(LoopConfig())}
