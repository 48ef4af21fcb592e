"""What each equipped equipage flew, in words: the loop's configuration, what flies the
equipage, the volume it protected and its fallback volumes (as planner.volumes builds them), its
key settings and how they differ from the loop's defaults."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from planner.volumes import fallback_cylinders, settings_cylinder
from reports.rundir.manifest import Manifest
from reports.rundir.schema import BASELINE
from reports.tagging import Src, _at, _mapping, num, plain


def default_loop(manifest: Manifest) -> dict[str, Any] | None:
    """The loop's default config when the directory was written, as its writer recorded it
    (None: a manifest written before it recorded one)."""
    defaults = manifest.config.get("defaults")
    return defaults if isinstance(defaults, dict) else None


def loop_config_name(manifest: Manifest) -> str:
    """The loop's configuration in words, as the writer named it (`Manifest.config`): the
    defaults, a shipped config by name, or its own."""
    kind, name = manifest.config.get("kind"), manifest.config.get("name")
    if kind == "defaults":
        text = "the closed loop's flight-tuned defaults (harness.flight.config.LoopConfig)"
        flown = _mapping(manifest.spec.loop.get("aircraft")).get("name")
        return text + (f", flying the {flown} within its own limits" if flown else "")
    if kind == "shipped":
        return f"the shipped configuration {name!r} (harness/flight/configs/{name}.toml)"
    if kind == "own":
        return "a configuration of its own (the command's config file; every value under The run)"
    return (
        "not named in the manifest (written before its writer named it; every value under The run)"
    )


# equipage -> (what it is, the loop config's key of its settings)
PLANNERS: dict[str, tuple[str, str]] = {
    "local-level": ("the local-level path planner of Sahawneh & Beard (2017)", "planner"),
    "local-level-wc": ("the local-level planner sized from the well-clear volume", "planner_wc"),
    "mvp": ("Modified Voltage Potential (Eby 1994)", "mvp"),
    "bands": ("DAIDALUS/DO-365-style heading and vertical-rate bands", "bands"),
}


def flown_volume(manifest: Manifest, equipage: str) -> tuple[str, float, float] | None:
    """("planning" | "protected", radius, half-height) of the volume the equipage protected:
    as the writer recorded it (manifest.volumes, from planner.volumes' function the flight
    uses), or, for a manifest written before it recorded them, that function on the recorded
    settings; None for an equipage with no volume."""
    recorded = manifest.volumes.get(equipage)
    if isinstance(recorded, Mapping):
        return (
            str(recorded["volume"]),
            float(recorded["radius_m"]),
            float(recorded["half_height_m"]),
        )
    key = PLANNERS.get(equipage, ("", equipage))[1]
    got = settings_cylinder(_mapping(manifest.spec.loop.get(key)))
    return None if got is None else (got[0], got[1].radius_m, got[1].half_height_m)


# A local-level equipage -> the loop config's key of its fallback (d_s, h_s) pairs.
FALLBACK_KEYS = {"local-level": "fallback_volumes_m", "local-level-wc": "fallback_volumes_wc_m"}


def fallback_volumes(manifest: Manifest, equipage: str) -> list[tuple[str, float, float]] | None:
    """The planning volumes ("planning", radius, half-height) a local-level equipage plans
    again with, in turn, when a plan does not clear its own: as the writer recorded them
    (manifest.volumes' "fallbacks", from planner.volumes' fallback_configs, which the flight
    builds its fallback planners with), or that module's fallback_cylinders on the recorded
    pairs; None for an equipage with no fallback volumes."""
    if equipage not in FALLBACK_KEYS:
        return None
    recorded = _mapping(manifest.volumes.get(equipage)).get("fallbacks")
    if isinstance(recorded, Sequence):
        return [("planning", float(c["radius_m"]), float(c["half_height_m"])) for c in recorded]
    pairs = manifest.spec.loop.get(FALLBACK_KEYS[equipage])
    if not isinstance(pairs, Sequence):
        return None
    return [
        ("planning", c.radius_m, c.half_height_m)
        for c in fallback_cylinders([(float(d), float(h)) for d, h in pairs])
    ]


def fallback_text(manifest: Manifest, equipage: str) -> str:
    """The fallback volumes in words, each number tagged with where the manifest holds it;
    "" for an equipage with none to state."""
    found = fallback_volumes(manifest, equipage)
    if found is None:
        return ""
    if not found:
        return "no fallback volume: a plan that does not clear it is flown as it is"
    if "fallbacks" in _mapping(manifest.volumes.get(equipage)):
        srcs = [
            (
                ("manifest", f"volumes/{equipage}/fallbacks/{i}/radius_m"),
                ("manifest", f"volumes/{equipage}/fallbacks/{i}/half_height_m"),
                "",
            )
            for i in range(len(found))
        ]
    else:
        key = f"spec/loop/{FALLBACK_KEYS[equipage]}"
        srcs = [
            (("manifest", f"{key}/{i}/0"), ("manifest", f"{key}/{i}/1"), "half")
            for i in range(len(found))
        ]
    each = [
        f"radius {num(radius, r_src)} m, \u00b1{num(half, h_src, of)} m vertically"
        for (_, radius, half), (r_src, h_src, of) in zip(found, srcs, strict=True)
    ]
    return "when no plan clears it, the fallback planning volumes in turn: " + ", then ".join(each)


def volume_text(
    volume: tuple[str, float, float], manifest: Manifest | None = None, equipage: str = ""
) -> str:
    """A volume in words; given its manifest and equipage, its numbers tagged with where the
    manifest holds them (recorded, or the settings planner.volumes reads: h_s halved)."""
    kind, radius, half = volume
    r_src: Src | None = None
    h_src: Src | None = None
    of = ""
    if manifest is not None and equipage in manifest.volumes:
        r_src = ("manifest", f"volumes/{equipage}/radius_m")
        h_src = ("manifest", f"volumes/{equipage}/half_height_m")
    elif manifest is not None:
        key = f"spec/loop/{PLANNERS.get(equipage, ('', equipage))[1]}"
        if kind == "planning":
            r_src, h_src, of = ("manifest", f"{key}/d_s"), ("manifest", f"{key}/h_s"), "half"
        else:
            r_src = ("manifest", f"{key}/protected_horizontal_m")
            h_src = ("manifest", f"{key}/protected_vertical_m")
    return f"{kind} volume radius {num(radius, r_src)} m, \u00b1{num(half, h_src, of)} m vertically"


def _key_settings(settings: Mapping[str, Any], src: Src | None = None) -> list[str]:
    keys = []
    if "r" in settings:
        keys.append(
            f"graph r {num(settings.get('r'), _at(src, 'r'))} m, m "
            f"{num(settings.get('m'), _at(src, 'm'))}, k "
            f"{num(settings.get('k'), _at(src, 'k'))}"
        )
    if "collision_check" in settings:
        keys.append(f"collision check {settings['collision_check']}")
    if "look_ahead_s" in settings:
        keys.append(f"look-ahead {num(settings.get('look_ahead_s'), _at(src, 'look_ahead_s'))} s")
    return keys


def equipage_text(
    loop: Mapping[str, Any],
    equipage: str,
    defaults: Mapping[str, Any] | None,
    volume: tuple[str, float, float] | None = None,
    manifest: Manifest | None = None,
) -> str:
    """One equipped equipage: what flies it, the volume it protected (`flown_volume`), its key
    settings, how they differ from the loop's defaults (or its configuration's name)."""
    # An equipage the loop config has no key of (daidalus, a plugin, an external process):
    # what the writer recorded of it (harness.equipages.equipage_record), its label and source.
    recorded = _mapping(_mapping(loop.get("equipages")).get(equipage))
    if equipage in PLANNERS:
        what, key = PLANNERS[equipage]
        settings = _mapping(loop.get(key))
        src: Src = ("manifest", f"spec/loop/{key}")
    else:
        key = ""  # its settings are the record's; the loop's defaults hold none of them
        what = str(recorded.get("label") or "an equipage the manifest does not describe")
        source = recorded.get("source")
        if source in ("plugin", "module", "config"):
            origin = " ".join(
                str(recorded[k]) for k in ("distribution", "version", "where") if recorded.get(k)
            )
            what += f", {source} {origin}".rstrip()
        settings = _mapping(recorded.get("settings"))
        src = ("manifest", f"spec/loop/equipages/{equipage}/settings")
    parts = [volume_text(volume, manifest, equipage)] if volume is not None else []
    fallback = fallback_text(manifest, equipage) if manifest is not None else ""
    parts += [fallback] if fallback else []
    parts += _key_settings(settings, src)
    if settings.get("name"):
        parts.append(f"configuration {settings['name']!r}")
    elif isinstance(settings.get("configuration"), str):
        parts.append(f"configuration {settings['configuration']!r}")
    elif defaults is not None and settings and equipage in PLANNERS:
        default = _mapping(defaults.get(key))
        changed = [k for k, v in settings.items() if k in default and default[k] != v]
        if changed:
            parts.append(
                "the loop's defaults changed in "
                + ", ".join(f"{k} = {num(settings[k], _at(src, k))}" for k in changed)
            )
    return f"{equipage!r}: {what}" + (f" ({'; '.join(parts)})" if parts else "")


def planner_text(manifest: Manifest) -> str:
    """The loop's configuration (its name, or that it is its own), then each equipped
    equipage: what flies it, its key settings and how they differ from the defaults."""
    return plain(_planner_text(manifest))


def _planner_text(manifest: Manifest) -> str:
    spec = manifest.spec
    equipped = [e for e in spec.equipages if e != BASELINE]
    if not equipped:
        return "none: every run flew unequipped"
    defaults = default_loop(manifest)
    each = "; ".join(
        equipage_text(spec.loop, eq, defaults, flown_volume(manifest, eq), manifest)
        for eq in equipped
    )
    return (
        f"configuration: {loop_config_name(manifest)}. {each}; unequipped {BASELINE!r} "
        "flies the mission"
    )
