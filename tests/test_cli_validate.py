"""`wellclear validate` on an MIT LL model's settings: the altitude layer's band is the
parameter file's (its L boundaries), and a band that does not cover the ownship's altitudes
is one warning line naming both bands (the file stays ok: a study may move higher tracks down
on purpose); the shipped settings draw in a layer that covers them."""

from __future__ import annotations

from pathlib import Path

import pytest

from encounters.mitll.model import MitllEncounterModel
from encounters.random_model import MODELS_DIR
from harness.cli.main import main

SHIPPED = MODELS_DIR / "mitll.toml"
FWSE = 'parameter_file = "uncor_1200only_fwse_v1p2"'


def test_the_layer_band_is_the_parameter_file_s() -> None:
    model = MitllEncounterModel.from_toml(SHIPPED)
    assert model.layer_band_ft() == (50.0, 500.0)
    assert model.layer_mismatch() is None  # 100-400 ft AGL lies in 50-500


def test_a_layer_that_misses_the_ownship_s_altitudes_is_one_warning_naming_both_bands(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = SHIPPED.read_text()
    assert FWSE in text
    standard = tmp_path / "standard.toml"
    standard.write_text(text.replace(FWSE, 'parameter_file = "uncor_1200code_v2p1"'))
    assert main(["validate", str(standard)]) == 0
    out, err = capsys.readouterr()
    assert out == f"ok {standard} (encounter model 'mitll')\n"
    (line,) = err.strip().splitlines()
    assert line.startswith(
        f"wellclear: warning: {standard}: intruder.altitude_layer: layer 1 "
        "of uncor_1200code_v2p1 is 500-1200 ft AGL, which does not cover "
        "the ownship's 100-400 ft AGL (ownship.altitude_ft)"
    ), line
    # the shipped file: no warning
    assert main(["validate", str(SHIPPED)]) == 0
    assert capsys.readouterr().err == ""


def test_the_shipped_comment_does_not_give_one_band_for_every_file() -> None:
    text = SHIPPED.read_text()
    comment = text.split("altitude_layer = 1", 1)[1].split("class =", 1)[0]
    assert "50-500 ft AGL in" in comment and "500-1200 ft in" in comment
    assert "uncor_1200code_v2p1" in comment
