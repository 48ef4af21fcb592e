"""The MIT LL model on the command line: `wellclear models`, validate, sample, run, batch."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from encounters import mitll
from encounters.random_model import MODELS_DIR, shipped_models
from harness.cli.main import main

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

FWSE = "uncor_1200only_fwse_v1p2"


def _sha(name: str) -> str:
    import hashlib

    return hashlib.sha256(mitll.vendored_path(name).read_bytes()).hexdigest()


def test_models_lists_the_shipped_models_and_parameter_files(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["models"]) == 0
    out = capsys.readouterr().out
    names = [name for name, _, _ in shipped_models()]
    assert names == sorted(p.stem for p in MODELS_DIR.glob("*.toml"))
    assert {"default", "mitll"} <= set(names)
    for name, kind, description in shipped_models():
        assert re.search(rf"^  {name} +{kind} +{re.escape(description)}$", out, re.MULTILINE)
        assert description
    about = mitll.vendored_descriptions()
    for f in mitll.vendored_models():
        assert about[f]  # every shipped file is described in data/README.md
        assert re.search(rf"^  {f} +{re.escape(about[f])}$", out, re.MULTILINE)


def test_validate_reads_model_files(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    files = [str(MODELS_DIR / "mitll.toml"), str(MODELS_DIR / "default.toml")]
    assert main(["validate", *files]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out == [
        f"ok {files[0]} (encounter model 'mitll')",
        f"ok {files[1]} (encounter model 'default')",
    ]
    bad = tmp_path / "bad.toml"
    bad.write_text('kind = "mitll"\n[intruder]\naltitude_layer = 7\n')
    assert main(["validate", str(bad), files[0]]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"wellclear: error: {bad}: intruder.altitude_layer: 7 is not a bin of L (1 to 4)"
    ]


def test_batch_and_sample_refuse_a_bad_model_file(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('kind = "mitll"\n[proposal]\ncore_fraction = 1.0\n')
    out = tmp_path / "run"
    for argv in (
        ["batch", "--model", str(bad), "--n", "2", "--out", str(out)],
        ["sample", "--model", str(bad), "--n", "2", "--seed", "1", "--out", str(out)],
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(
            f"wellclear: error: {bad}: proposal.core_fraction: "
        ), err
        assert not out.exists()


def test_sampled_files_validate_and_fly(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    # sample writes tabulated intruders; validate and run read them back; JSBSim flies them.
    d = tmp_path / "enc"
    assert main(["sample", "--model", "mitll", "--n", "2", "--seed", "3", "--out", str(d)]) == 0
    files = sorted(d.glob("*.toml"))
    assert [f.name for f in files] == ["rnd-3-0.toml", "rnd-3-1.toml"]
    assert main(["validate", *map(str, files)]) == 0
    text = files[0].read_text()
    assert "[intruders.track]" in text and FWSE in text
    capsys.readouterr()
    out = tmp_path / "run"
    assert main(["run", str(files[0]), "--equipage", "both", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert {"none", "local-level"} <= set(summary)
    assert all(s["status"] == "ok" for s in summary.values())


def test_a_batch_of_the_mitll_model_reports_weighted_and_names_its_file(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out = tmp_path / "batch"
    # two workers: the model travels to real processes, which read the file themselves
    assert (
        main(
            [
                "batch",
                "--model",
                "mitll",
                "--n",
                "4",
                "--seed",
                "2",
                "--out",
                str(out),
                "--workers",
                "2",
                "--no-progress",
            ]
        )
        == 0
    )
    line = capsys.readouterr().out
    assert "weighted P" in line and "effective sample size" in line
    manifest = json.loads((out / "manifest.json").read_text())
    model = manifest["spec"]["source"]["model"]
    assert model["parameter_file"] == f"{FWSE}.txt"
    assert model["sha256"] == _sha(FWSE)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["weighted"] is True and 0 < summary["n_effective"] <= 4
    assert "p_nmac_weighted" in summary["equipages"]["none"]
    html = (out / "report.html").read_text()
    headline = html[html.index('id="headline-table"') :]
    headline = headline[: headline.index("</table>")]
    figures = re.findall(r'data-figure="([^"]+)"', headline)
    # the weighted estimates first, then the sample's own
    assert figures[:5] == ["encounters", "p_nmac_weighted", "p_lowc_weighted", "p_nmac", "p_lowc"]
    assert 'data-summary="n_effective"' in headline
    assert "over this sample (not the airspace)" in headline  # the sample's rows, labelled
    conditions = html[html.index('id="conditions"') : html.index('id="headline-table"')]
    assert f"parameter file {FWSE}.txt, sha256 {_sha(FWSE)}" in conditions
    assert "uniform in 0-4000 ft" in conditions  # what one encounter is


def test_a_settings_file_names_another_parameter_file(tmp_path: Path) -> None:
    settings = tmp_path / "standard.toml"
    settings.write_text(
        (MODELS_DIR / "mitll.toml")
        .read_text()
        .replace(f'parameter_file = "{FWSE}"', 'parameter_file = "uncor_1200code_v2p1"')
    )
    out = tmp_path / "batch"
    assert (
        main(
            [
                "batch",
                "--model",
                str(settings),
                "--n",
                "2",
                "--seed",
                "4",
                "--out",
                str(out),
                "--workers",
                "1",
                "--no-progress",
            ]
        )
        == 0
    )
    model = json.loads((out / "manifest.json").read_text())["spec"]["source"]["model"]
    assert model["parameter_file"] == "uncor_1200code_v2p1.txt"
    assert model["sha256"] == _sha("uncor_1200code_v2p1")


def _sample_in_worker(index: int) -> object:
    from encounters import model_from_name, sample

    return sample(9, index, model_from_name("mitll"))


def test_a_worker_process_samples_the_same_encounters() -> None:
    # Spawned processes read the parameter file themselves (the model pickles as its
    # settings and the file's sha256): encounter i of a seed is the same in any process.
    import multiprocessing
    import pickle
    from concurrent.futures import ProcessPoolExecutor

    from encounters import model_from_name, sample

    model = model_from_name("mitll")
    here = [sample(9, i, model) for i in range(3)]
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        there = list(pool.map(_sample_in_worker, range(3)))
        sent = list(pool.map(sample, [9] * 3, range(3), [model] * 3))
    assert there == here and sent == here
    assert pickle.loads(pickle.dumps(model)).to_dict() == model.to_dict()
