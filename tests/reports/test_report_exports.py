"""The report's worst encounters name the commands that take each into DAIDALUS and Tacview
(the manifest's export template, filled in): printed in a real report, they run, and what
they write reads back (`wellclear import` of the .daa). A manifest written before it had the
template still reads; its report leaves the export commands out."""

from __future__ import annotations

import html
import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

import encounters
from encounters.daa import read_daa
from reports import build_report
from reports.rundir.errors import ManifestError
from reports.rundir.files import MANIFEST
from reports.rundir.manifest import Manifest, Source, Spec, read_manifest

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

EXPORT_LINE = re.compile(r"into (DAIDALUS|Tacview): <code>([^<]*)</code>")


def _cli(argv: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    assert argv[0] == "wellclear"
    return subprocess.run(
        [sys.executable, "-m", "harness.cli", *argv[1:]],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
    )


def printed_exports(report: Path) -> list[tuple[str, list[str]]]:
    """(tool, argv) of every export command the report prints, in order."""
    text = report.read_text(encoding="utf-8")
    return [(tool, shlex.split(html.unescape(cmd))) for tool, cmd in EXPORT_LINE.findall(text)]


@pytest.mark.parametrize("which", ["sampled", "markup-id"])
def test_the_printed_export_commands_run_and_read_back(
    which: str, batch_dir: Path, hostile_batch: Path, tmp_path: Path
) -> None:
    run = batch_dir if which == "sampled" else hostile_batch
    report = run / "report.html"  # written by `wellclear batch` itself
    exports = printed_exports(report)
    assert exports, "the report prints no export command"
    tools = [tool for tool, _ in exports]
    assert tools == ["DAIDALUS", "Tacview"] * (len(tools) // 2)  # both, beside each re-run
    manifest = read_manifest(run)
    assert manifest.export  # the CLI stored the template
    (_, daa_argv), (_, acmi_argv) = exports[:2]
    for argv, fmt in ((daa_argv, "daa"), (acmi_argv, "acmi")):
        assert argv[:3] == ["wellclear", "export", str(run)]
        assert argv[argv.index("--format") + 1] == fmt
        assert argv[argv.index("--equipage") + 1] == "local-level"  # the equipped flight
        done = _cli(argv, tmp_path)
        assert done.returncode == 0, done.stderr
        assert done.stderr == ""
    daa = tmp_path / daa_argv[daa_argv.index("--out") + 1]
    acmi = tmp_path / acmi_argv[acmi_argv.index("--out") + 1]
    assert daa.is_file() and acmi.is_file()
    assert acmi.read_text(encoding="utf-8").startswith("FileType=text/acmi/tacview\n")
    # the encounter is the report's first worst one, and import reads the file back
    (eid,) = {a.split("=", 1)[1] for a in daa_argv if a.startswith("--encounter=")}
    first = re.search(
        r'<section class="encounter" id="worst-1">\s*<h3>1\. ([^:]*):',
        report.read_text(encoding="utf-8"),
    )
    assert first is not None and html.unescape(first.group(1)) == eid
    states = read_daa(daa)
    assert states.names[0] == "ownship"
    toml = tmp_path / "back.toml"
    done = _cli(["wellclear", "import", str(daa), "--out", str(toml)], tmp_path)
    assert done.returncode == 0, done.stderr
    back = encounters.load(toml)
    flown = (
        encounters.encounter_from_dict(manifest.spec.source.encounters[0])
        if manifest.spec.source.encounters
        else None
    )
    if flown is not None:
        assert len(back.intruders) == len(flown.intruders)
    assert len(back.intruders) == len(states.names) - 1 >= 1


def test_a_manifest_without_the_export_template_reads_and_its_report_omits_it(
    run_copy: Path,
) -> None:
    path = run_copy / MANIFEST
    value = json.loads(path.read_text())
    assert value.pop("export")  # as a batch wrote it before the template existed
    path.write_text(json.dumps(value))
    manifest = read_manifest(run_copy)
    assert manifest.export == ()
    assert manifest.export_command(str(run_copy), 0, "x", "local-level", "daa") == ""
    report = build_report(run_copy)
    text = report.read_text(encoding="utf-8")
    assert "re-run alone: <code>wellclear batch" in text  # the re-run commands stay
    assert printed_exports(report) == []
    assert "into DAIDALUS" not in text


def test_a_bad_export_template_is_refused_naming_the_field(run_copy: Path) -> None:
    path = run_copy / MANIFEST
    value = json.loads(path.read_text())
    value["export"] = ["wellclear", "export", "{run_dir}", "--out", "{nope}.daa"]
    path.write_text(json.dumps(value))
    with pytest.raises(ManifestError) as info:
        read_manifest(run_copy)
    assert info.value.field == "export" and "nope" in str(info.value)


def test_export_command_fill_in() -> None:
    from harness.cli.batch import EXPORT_TEMPLATE

    spec = Spec(
        seed=1,
        n=1,
        first=0,
        equipages=("none", "local-level"),
        source=Source("model", model={"model": "random"}),
        loop={},
        seeding="",
    )
    m = Manifest(kind="batch", command="", time="", spec=spec, versions={}, export=EXPORT_TEMPLATE)
    command = m.export_command("runs/my run", 3, "-odd <id>", "local-level", "acmi")
    assert shlex.split(command) == [
        "wellclear",
        "export",
        "runs/my run",
        "--encounter=-odd <id>",
        "--equipage",
        "local-level",
        "--format",
        "acmi",
        "--out",
        "odd--id--local-level.acmi",
    ]
    assert shlex.split(m.export_command("-dir", 0, "e", "none", "daa"))[2] == "./-dir"
