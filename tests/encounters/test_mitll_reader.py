"""The MIT LL parameter-file reader: every shipped file loads with the structure the README
describes, and broken copies are refused with one line naming the file and the section."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from encounters.errors import InputError
from encounters.mitll import (
    DATA_DIR,
    MitllFormatError,
    read,
    vendored,
    vendored_models,
    vendored_path,
)

BAD_DIR = Path(__file__).resolve().parents[1] / "data" / "bad_mitll"
SHARED_DIR = Path("/work/shared/data/mitll")
STANDARD = "uncor_1200code_v2p1"
SHIPPED = (
    "balloon_v1",
    "glider_v1",
    "uncor_1200code_v2p1",
    "uncor_1200exclude_fwse_v1p2",
    "uncor_1200only_fwse_v1p2",
    "weatherballoon_v1",
)

# Broken copies of balloon_v1.txt (the smallest complete file): name -> (section, fragment).
BAD = {
    "empty.txt": ("labels_initial", "missing (the file is empty"),
    "text-before-first-header.txt": ("labels_initial", "text before the first section header"),
    "not-text.txt": ("file", "not a text file"),
    "truncated-in-N_initial.txt": ("labels_transition", "the file ends after N_initial"),
    "truncated-before-boundaries.txt": ("boundaries", "the file ends after N_transition"),
    "truncated-in-resample_rates.txt": ("resample_rates", "1 number, expected 2"),
    "sections-out-of-order.txt": ("r_initial", "expected '# G_initial'"),
    "unknown-section.txt": ("comments", "unexpected section header (after resample_rates)"),
    "labels_initial-unquoted.txt": ("labels_initial", "not a quoted variable name"),
    "labels_initial-duplicate.txt": ("labels_initial", '"L" named twice'),
    "labels_transition-unknown-variable.txt": ("labels_transition", "no initial variable"),
    "labels_transition-missing-copy.txt": ("labels_transition", "copy but no (t) copy"),
    "G_initial-cycle.txt": ("G_initial", "a cycle: L -> \\dot h -> L"),
    "G_initial-entry-2.txt": ("G_initial", "entries must be 0 or 1"),
    "G_initial-short-row.txt": ("G_initial", "row 1: 1 number, expected 2"),
    "G_initial-missing-row.txt": ("G_initial", "1 row, expected 2"),
    "G_transition-self-loop.txt": ("G_transition", "a cycle: \\dot h(t+1) -> \\dot h(t+1)"),
    "G_transition-parent-of-static.txt": ("G_transition", '"L" has parents'),
    "G_transition-parent-of-t.txt": ("G_transition", '"\\dot h(t)" has parents'),
    "r_initial-zero-bins.txt": ("r_initial", "fewer than 1 bin"),
    "r_initial-fraction.txt": ("r_initial", "not an integer: '7.5'"),
    "r_transition-mismatch.txt": ("r_transition", '"\\dot h(t+1)" has 6 bins'),
    "N_initial-one-short.txt": ("N_initial", "31 numbers, expected 32"),
    "N_transition-one-extra.txt": ("N_transition", "50 numbers, expected 49"),
    "N_initial-non-numeric.txt": ("N_initial", "not a number: '55x6'"),
    "N_initial-nan.txt": ("N_initial", "not finite: 'nan'"),
    "N_transition-negative.txt": ("N_transition", "negative count -19"),
    "table-totals-differ.txt": ("N_initial", "table totals differ"),
    "child-marginal-mismatch.txt": ("N_initial", 'gives "L" bin 1 a count of 28312, its own'),
    "boundaries-not-increasing.txt": ("boundaries", '"L": edges not increasing'),
    "boundaries-too-few-edges.txt": ("boundaries", '"L": 4 edges, expected 5'),
    "boundaries-missing-line.txt": ("boundaries", "1 line, expected 2"),
    "resample_rates-above-1.txt": ("resample_rates", "1.5 is not a probability"),
    "resample_rates-extra.txt": ("resample_rates", "3 numbers, expected 2"),
}


def refused(path: Path) -> MitllFormatError:
    with pytest.raises(MitllFormatError) as info:
        read(path)
    return info.value


def check_one_line(err: MitllFormatError, path: Path, section: str, fragment: str) -> None:
    text = str(err)
    assert isinstance(err, InputError)  # the CLI prints it as one line and exits 2
    assert "\n" not in text
    assert text.startswith(f"{path}: {section}: "), text
    assert err.section == section
    assert fragment in err.problem, text


def test_the_shipped_files() -> None:
    assert vendored_models() == SHIPPED
    assert (DATA_DIR / "LICENSE").read_text().startswith("BSD 2-Clause License")
    assert "DISTRIBUTION STATEMENT A" in (DATA_DIR / "README.md").read_text()
    assert vendored_path("balloon_v1.txt") == DATA_DIR / "balloon_v1.txt"
    with pytest.raises(InputError, match="not a shipped MIT LL model"):
        vendored_path("uncor_9999")


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_file_loads(name: str) -> None:
    params = read(vendored_path(name))
    for net in (params.initial, params.transition):
        assert sorted(net.order) == list(range(len(net.labels)))
        position = {v: k for k, v in enumerate(net.order)}
        assert all(position[p] < position[i] for i, ps in enumerate(net.parents) for p in ps)
    dynamic = {params.initial.labels[i] for i in params.dynamic}
    for t, t1 in params.temporal_map:
        assert params.transition.labels[t] == params.transition.labels[t1][:-5] + "(t)"
    assert len(dynamic) == len(params.temporal_map) >= 1


@pytest.mark.skipif(not SHARED_DIR.is_dir(), reason="the shared data folder is not here")
def test_every_file_of_the_shared_folder_loads_and_the_shipped_copies_are_unchanged() -> None:
    files = sorted(SHARED_DIR.glob("*.txt"))
    assert [p.stem for p in files] == list(SHIPPED)
    for path in files:
        assert read(path).sha256 == read(vendored_path(path.stem)).sha256
        assert path.read_bytes() == vendored_path(path.stem).read_bytes()


def test_the_standard_model_as_the_readme_describes_it() -> None:
    p = read(vendored_path(STANDARD))
    assert p.initial.labels == ("G", "A", "L", "v", "\\dot v", "\\dot h", "\\dot \\psi")
    assert p.initial.r == (4, 4, 4, 8, 5, 7, 7)
    # fully connected in index order
    assert p.initial.parents == tuple(tuple(range(i)) for i in range(7))
    assert [t.shape for t in p.initial.counts if t is not None] == [
        (1, 4),
        (4, 4),
        (16, 4),
        (64, 8),
        (512, 5),
        (2560, 7),
        (17920, 7),
    ]
    assert p.transition.labels[7:] == ("\\dot v(t+1)", "\\dot h(t+1)", "\\dot \\psi(t+1)")
    assert p.temporal_map == ((4, 7), (5, 8), (6, 9))
    assert p.initial_of == (0, 1, 2, 3, 4, 5, 6, 4, 5, 6)
    # 74,480 numbers = 5 x 7,840 + 7 x 3,920 + 7 x 1,120
    shapes = [t.shape for t in p.transition.counts if t is not None]
    assert shapes == [(7840, 5), (3920, 7), (1120, 7)]
    assert sum(a * b for a, b in shapes) == 74_480
    names = p.transition.labels
    assert [names[q] for q in p.transition.parents[8]] == [
        "A",
        "L",
        "\\dot v(t)",
        "\\dot h(t)",
        "\\dot \\psi(t)",
    ]
    assert all(t is None for t in p.transition.counts[:7])
    assert {float(t.sum()) for t in p.initial.counts if t is not None} == {486_848_502.0}
    assert p.boundaries[0] is None and p.boundaries[1] is None and p.boundaries[3] is not None
    assert list(p.boundaries[3]) == [0, 30, 60, 90, 120, 140, 165, 250, 300]
    assert p.zero_bins == (None, None, None, None, 2, 3, 3)
    assert p.resample_rates[5] == pytest.approx(0.0368651)
    assert p.sha256 == "24704dd14e5ff5df0291fa3ded567322d4ec5aa1c7ad4ca64392bfe69e80c4ee"


def test_the_readme_marginals_of_the_standard_model() -> None:
    model = vendored(STANDARD)
    speed = 100 * model.marginal("v")
    assert np.round(speed, 2).tolist() == [0.41, 2.40, 20.06, 41.00, 16.81, 11.66, 7.06, 0.58]
    assert round(100 * model.marginal("\\dot h")[3], 2) == 77.74
    assert round(100 * model.marginal("\\dot \\psi")[3], 1) == 88.5


def test_the_low_altitude_model_starts_at_50_ft() -> None:
    p = read(vendored_path("uncor_1200only_fwse_v1p2"))
    assert p.boundaries[2] is not None and p.boundaries[2][0] == 50.0
    assert p.initial.r[0] == 5


def test_the_glider_draws_among_the_next_step_variables_in_topological_order() -> None:
    p = read(vendored_path("glider_v1"))
    names = p.transition.labels
    order = [names[j] for j in p.transition.order if p.transition.counts[j] is not None]
    # \dot h(t+1) is a parent of \dot v(t+1) and \dot \psi(t+1); \dot \psi(t+1) of \dot v(t+1)
    assert order == ["\\dot h(t+1)", "\\dot \\psi(t+1)", "\\dot v(t+1)"]


@pytest.mark.parametrize("name", sorted(BAD))
def test_a_broken_copy_is_refused_with_one_line(name: str) -> None:
    path = BAD_DIR / name
    section, fragment = BAD[name]
    check_one_line(refused(path), path, section, fragment)


def test_the_corpus_is_all_listed() -> None:
    assert sorted(p.name for p in BAD_DIR.glob("*.txt")) == sorted(BAD)


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("fraction", [0.3, 0.9, 0.99])
def test_a_truncated_copy_of_the_standard_model_is_refused(tmp_path: Path, fraction: float) -> None:
    text = vendored_path(STANDARD).read_text()
    path = _write(tmp_path, "cut.txt", text[: int(len(text) * fraction)])
    # 30 % is inside N_initial's line, 90 % inside N_transition's, 99 % too
    expected = "labels_transition" if fraction < 0.5 else "boundaries"
    check_one_line(refused(path), path, expected, "truncated?")


def test_a_standard_model_with_a_short_count_line_is_refused(tmp_path: Path) -> None:
    lines = vendored_path(STANDARD).read_text().splitlines()
    k = lines.index("# N_initial") + 1
    lines[k] = " ".join(lines[k].split()[:-100])
    path = _write(tmp_path, "short.txt", "\n".join(lines))
    check_one_line(refused(path), path, "N_initial", "146416 numbers, expected 146516")


def test_a_standard_model_with_a_cycle_is_refused(tmp_path: Path) -> None:
    lines = vendored_path(STANDARD).read_text().splitlines()
    k = lines.index("# G_initial") + 7  # \dot \psi's row: make it a parent of G
    lines[k] = "1 0 0 0 0 0 0"
    path = _write(tmp_path, "cycle.txt", "\n".join(lines))
    check_one_line(refused(path), path, "G_initial", "a cycle: G -> ")


def test_a_glider_whose_transition_children_disagree_is_refused(tmp_path: Path) -> None:
    """Moving one count of \\dot v(t+1)'s table (5 bins; parents L, v, \\dot v(t), \\dot h(t+1),
    \\dot \\psi(t+1)) to the next L bin keeps the totals but not L's marginal, which the
    other children of L give."""
    lines = vendored_path("glider_v1").read_text().splitlines()
    k = lines.index("# N_transition") + 1
    numbers = lines[k].split()
    first = next(i for i, x in enumerate(numbers) if int(x) > 0 and (i // 5) % 4 < 3)
    numbers[first] = str(int(numbers[first]) - 1)
    numbers[first + 5] = str(int(numbers[first + 5]) + 1)  # the next configuration: L + 1
    lines[k] = " ".join(numbers)
    path = _write(tmp_path, "moved.txt", "\n".join(lines))
    check_one_line(refused(path), path, "N_transition", 'gives "L" bin 2 a count of')


def test_a_missing_file_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "nothing.txt"
    check_one_line(refused(path), path, "file", "cannot read")


def test_pyproject_ships_the_parameter_files_and_their_licence() -> None:
    """pyproject.toml's package-data patterns match every shipped file (a built wheel's
    listing was checked by hand: pip wheel . --no-deps)."""
    config = tomllib.loads((Path(__file__).resolve().parents[2] / "pyproject.toml").read_text())
    patterns = config["tool"]["setuptools"]["package-data"]["encounters"]
    root = DATA_DIR.parents[1]
    shipped = {str(p.relative_to(root)) for pattern in patterns for p in root.glob(pattern)}
    for name in (*SHIPPED, "LICENSE", "README.md"):
        wanted = f"mitll/data/{name}.txt" if name in SHIPPED else f"mitll/data/{name}"
        assert wanted in shipped, wanted
