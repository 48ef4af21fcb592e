"""`wellclear batch`'s arguments: the equipage list's errors say why, and the manifest names
the loop config it flew (the defaults, with `--aircraft` alone)."""

from __future__ import annotations

import argparse
import json

import pytest

from encounters.errors import InputError
from harness.cli.batch import build_spec, configure, manifest


def _args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    configure(parser)
    return parser.parse_args(["--n", "2", "--out", "unused", *argv])


@pytest.mark.parametrize(
    ("given", "reason"),
    [
        ("none,none", "bad list 'none,none': 'none' named twice"),
        (",", "bad list ',': it names no equipage"),
        ("none,zzz", "unknown 'zzz' (known: none, "),
    ],
)
def test_a_bad_equipage_list_says_why(given: str, reason: str) -> None:
    with pytest.raises(InputError) as caught:
        build_spec(_args("--equipage", given))
    assert reason in str(caught.value)
    assert "(known: (" not in str(caught.value)  # no Python tuple


def test_an_aircraft_without_a_config_flies_the_defaults_with_its_limits() -> None:
    args = _args("--equipage", "none,mvp", "--aircraft", "x8")
    spec = build_spec(args)
    record = manifest(spec, args).config
    assert record["kind"] == "defaults", record
    assert record["defaults"]["aircraft"]["name"] == spec.record().loop["aircraft"]["name"]
    # the loop's settings (its "equipages" records what was flown: labels, sources)
    loop = json.loads(json.dumps(spec.record().loop))
    assert "equipages" in loop
    assert record["defaults"] == {k: v for k, v in loop.items() if k != "equipages"}


def test_a_changed_config_is_still_its_own(tmp_path: object) -> None:
    from pathlib import Path

    cfg = Path(str(tmp_path)) / "loop.toml"
    cfg.write_text("[surveillance]\nrate_hz = 2.0\n")
    args = _args("--equipage", "none,local-level", "--aircraft", "x8", "--config", str(cfg))
    assert manifest(build_spec(args), args).config["kind"] == "own"
