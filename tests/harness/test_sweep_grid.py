"""A sweep's grid: read from a file or the arguments, every key and value checked as a config
file checks it (one line naming the source and the key, exit 2, nothing written), its points,
and the resume check that names the field that differs. No flight here (test_cli_sweep flies)."""

from __future__ import annotations

from pathlib import Path

import pytest

from encounters.errors import InputError
from harness.batch.runner import BatchSpec
from harness.batch.sweep import (
    SweepPlan,
    _grid_difference,
    check_grid,
    equipages_set,
    grid_from_toml,
    grid_points,
    shares_baseline,
    with_settings,
)
from harness.cli.main import main
from harness.cli.sweep import _split_values, _value


def test_points_are_every_combination_first_key_slowest() -> None:
    grid = {"a.x": (1, 2), "b.y": ("p", "q", "r")}
    assert grid_points(grid) == [
        {"a.x": 1, "b.y": "p"},
        {"a.x": 1, "b.y": "q"},
        {"a.x": 1, "b.y": "r"},
        {"a.x": 2, "b.y": "p"},
        {"a.x": 2, "b.y": "q"},
        {"a.x": 2, "b.y": "r"},
    ]


def test_settings_go_into_a_copy_of_the_base_document() -> None:
    base = {"surveillance": {"rate_hz": 1.0}, "equipage": {"local-level": {"d_s": 250.0}}}
    doc = with_settings(base, {"equipage.local-level.c_z": 5.0, "surveillance.range_m": 900.0})
    assert doc == {
        "surveillance": {"rate_hz": 1.0, "range_m": 900.0},
        "equipage": {"local-level": {"d_s": 250.0, "c_z": 5.0}},
    }
    assert base == {"surveillance": {"rate_hz": 1.0}, "equipage": {"local-level": {"d_s": 250.0}}}


def test_the_baseline_is_shared_only_when_every_key_is_an_equipped_setting() -> None:
    assert shares_baseline({"equipage.local-level.c_z": (1,), "equipage.bands.look_ahead_s": (1,)})
    assert not shares_baseline({"equipage.local-level.c_z": (1,), "surveillance.range_m": (1,)})
    assert not shares_baseline({"dt_s": (0.01,)})
    assert equipages_set(
        {
            "equipage.local-level.c_z": (1,),
            "equipage.mvp.mode": ("both",),
            "surveillance.range_m": (1.0,),
        }
    ) == {"local-level", "mvp"}


def test_a_point_is_the_base_config_with_its_settings() -> None:
    import encounters

    base = BatchSpec(seed=1, n=3, model=encounters.model_from_name("default"))
    grid = {"equipage.local-level.c_z": (5.0, 80.0), "equipage.local-level.d_s": (300.0,)}
    plan = SweepPlan.build(base, grid, {"surveillance": {"position_sigma_m": 3.0}}, "arguments")
    assert [p.name for p in plan.points] == ["p000", "p001"]
    assert plan.shared_baseline
    config = plan.points[1].spec.loop_config
    assert config is not None
    assert (config.planner.c_z, config.planner.d_s) == (80.0, 300.0)
    assert config.surveillance.position_sigma_m == 3.0
    assert plan.flown(plan.points[1]).equipages == ("local-level",)
    assert plan.baseline.equipages == ("none",)
    assert plan.points[1].spec.seed == 1 and plan.points[1].spec.n == 3


def test_grid_from_a_file(tmp_path: Path) -> None:
    path = tmp_path / "grid.toml"
    path.write_text(
        '[equipage.local-level]\nc_z = [5.0, 20.0]\nsearch = ["dijkstra"]\n'
        "[surveillance]\nrange_m = [800.0, 1600.0]\n"
    )
    assert grid_from_toml(path) == {
        "equipage.local-level.c_z": (5.0, 20.0),
        "equipage.local-level.search": ("dijkstra",),
        "surveillance.range_m": (800.0, 1600.0),
    }


@pytest.mark.parametrize(
    ("text", "key", "problem"),
    [
        ("[equipage.local-level]\nc_z = 5.0\n", "equipage.local-level.c_z", "must be a list"),
        ("[equipage.local-level\n", "file", "not TOML"),
        ("", "file", "names no setting"),
    ],
)
def test_a_bad_grid_file_names_its_key(tmp_path: Path, text: str, key: str, problem: str) -> None:
    path = tmp_path / "grid.toml"
    path.write_text(text)
    with pytest.raises(InputError) as exc:
        grid_from_toml(path)
    assert (exc.value.source, exc.value.field) == (str(path), key)
    assert problem in exc.value.problem


@pytest.mark.parametrize(
    ("grid", "key", "problem"),
    [
        ({"equipage.local-level.nope": (1.0,)}, "equipage.local-level.nope", "unknown key 'nope'"),
        ({"equipage.local-level.c_z": ("abc",)}, "equipage.local-level.c_z", "must be a number"),
        ({"equipage.local-level.m": (2.5,)}, "equipage.local-level.m", "must be an integer"),
        ({"equipage.local-level.d_s": (-5.0,)}, "equipage.local-level.d_s", "must be > 0"),
        ({"equipage.local-level.c_z": ()}, "equipage.local-level.c_z", "at least one value"),
        ({"equipage.local-level.c_z": (5.0, 5.0)}, "equipage.local-level.c_z", "given twice"),
        ({"equipage.wings.c_z": (5.0,)}, "equipage.wings", "unknown key 'wings'"),
        ({"surveillance.range_m": (float("inf"),)}, "surveillance.range_m", "finite"),
    ],
)
def test_each_value_is_checked_as_a_config_file_checks_it(
    grid: dict[str, tuple[object, ...]], key: str, problem: str
) -> None:
    with pytest.raises(InputError) as exc:
        check_grid(grid, dict.fromkeys(grid, "arguments"), {})
    assert (exc.value.source, exc.value.field) == ("arguments", key)
    assert problem in exc.value.problem


def test_set_values_split_outside_brackets_and_read_as_toml() -> None:
    assert _split_values("5, 20,80") == ["5", "20", "80"]
    assert _split_values("[[100, 30]],[[150, 50], [200, 60]]") == [
        "[[100, 30]]",
        "[[150, 50], [200, 60]]",
    ]
    assert [_value(v) for v in ("5", "1.5e2", '"swept"', "swept", "[[1, 2]]")] == [
        5,
        150.0,
        "swept",
        "swept",
        [[1, 2]],
    ]


def test_a_resume_names_the_grid_key_that_differs() -> None:
    stored = {"equipage.local-level.c_z": [5.0, 20.0]}
    assert _grid_difference(stored, {"equipage.local-level.c_z": [5.0, 20.0]}) is None
    assert _grid_difference(stored, {"equipage.local-level.c_z": [5.0, 80.0]}) == (
        "grid.equipage.local-level.c_z",
        [5.0, 20.0],
        [5.0, 80.0],
    )
    assert _grid_difference(
        stored, {"equipage.local-level.c_z": [5.0, 20.0], "equipage.local-level.d_s": [300.0]}
    ) == ("grid.equipage.local-level.d_s", None, [300.0])
    assert _grid_difference(stored, {"equipage.local-level.d_s": [5.0, 20.0]})[0] == (
        "grid.equipage.local-level.d_s"
    )


@pytest.mark.parametrize(
    ("extra", "line"),
    [
        (
            ["--set", "equipage.local-level.nope=1,2"],
            "arguments: equipage.local-level.nope: unknown key 'nope'",
        ),
        (
            ["--set", "equipage.local-level.c_z=5,abc"],
            "arguments: equipage.local-level.c_z: must be a number, got 'abc'",
        ),
        (
            ["--set", "equipage.local-level.c_z"],
            "arguments: --set: expected NAME=V1,V2,..., got 'equipage.local-level.c_z'",
        ),
        (
            ["--set", "equipage.local-level.c_z=5", "--set", "equipage.local-level.c_z=6"],
            "arguments: --set: equipage.local-level.c_z is set by another --set too",
        ),
        ([], "arguments: --set: a sweep needs a grid"),
        (
            ["--set", "equipage.bands.look_ahead_s=30,60"],
            "arguments: --equipage: the grid sets equipage.bands.look_ahead_s, "
            "but bands is not flown",
        ),
        (
            ["--set", "equipage.local-level.c_z=5,20", "--equipage", "local-level"],
            "arguments: --equipage: a sweep compares every point with the unequipped none",
        ),
        (
            ["--set", "equipage.local-level.c_z=5,20", "--n", "0"],
            "arguments: --n: must be a positive integer, got 0",
        ),
        (
            ["--set", "equipage.local-level.c_z=5,20", "--config", "no-such-config"],
            "no-such-config: file: no such file or shipped config",
        ),
    ],
)
def test_bad_arguments_are_one_line_and_write_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], line: str
) -> None:
    out = tmp_path / "sweep"
    argv = ["sweep", "--n", "2", "--seed", "1", "--out", str(out), "--no-progress", *extra]
    if "--n" in extra:
        argv[1:3] = []
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith(f"wellclear: error: {line}"), err
    assert not out.exists()


def test_a_bad_grid_file_is_named_in_the_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    grid = tmp_path / "grid.toml"
    grid.write_text("[equipage.local-level]\nc_z = [5.0, true]\n")
    out = tmp_path / "sweep"
    assert main(["sweep", "--n", "2", "--out", str(out), "--grid", str(grid)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"wellclear: error: {grid}: equipage.local-level.c_z: must be a number, got True"
    )
    assert (
        main(
            [
                "sweep",
                "--n",
                "2",
                "--out",
                str(out),
                "--grid",
                str(grid),
                "--set",
                "equipage.local-level.c_z=1",
            ]
        )
        == 2
    )
    assert "is set by --grid's file too" in capsys.readouterr().err
    assert not out.exists()
