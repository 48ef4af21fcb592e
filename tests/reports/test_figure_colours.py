"""Every equipage gets a colour: the shipped ones their own, any other (a plugin, an external
process) one picked by its name, never the volumes' red or orange."""

from __future__ import annotations

from reports.figures import COLOURS, FALLBACK_COLOURS, NMAC_COLOUR, WELL_CLEAR_COLOUR, _colour


def test_the_shipped_equipages_have_distinct_colours() -> None:
    names = ("none", "local-level", "local-level-wc", "mvp", "bands", "daidalus")
    colours = [_colour(n) for n in names]
    assert len(set(colours)) == len(names)
    assert all(c == COLOURS[n] for n, c in zip(names, colours, strict=True))


def test_an_unknown_equipage_keeps_its_colour_and_avoids_the_volumes() -> None:
    names = [f"plugin-{i}" for i in range(40)] + ["my_daa:turn_right", "acas-sxu"]
    picked = {n: _colour(n) for n in names}
    assert picked == {n: _colour(n) for n in names}  # the same name, the same colour
    assert set(picked.values()) <= set(FALLBACK_COLOURS)
    assert len(set(picked.values())) > 1  # not one colour for every plugin
    assert not {NMAC_COLOUR, WELL_CLEAR_COLOUR} & set(picked.values())
    assert not set(FALLBACK_COLOURS) & set(COLOURS.values())
