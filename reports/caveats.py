"""The warnings a batch's own numbers raise (`caveats`), most important first, each derived
from the summary.json or manifest.json value it states."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from reports.conditions import air, is_truth
from reports.equipages import PLANNERS, flown_volume
from reports.rundir.manifest import Manifest
from reports.rundir.schema import BASELINE
from reports.source_model import _model_config
from reports.stats import against_baseline
from reports.tagging import _g, _num
from reports.volumes import volumes

# A caveat on the loss of well clear from this fraction of equipped encounters on.
LOWC_MOST = 0.5


Part = dict[str, str]
# How a part's number is made from its source value (the page's data-of attribute).
OF_PERCENT, OF_HALF, OF_PERIOD_MS, OF_COUNT = "percent", "half", "period_ms", "count"


@dataclass(frozen=True)
class Caveat:
    """One warning: a stable key (the page's data-caveat attribute) and its sentence as parts:
    text, and for each number the file ("summary" or "manifest") and "/"-separated path of the
    value it states (and "of" when it is made from it: a percentage, a half, a period)."""

    key: str
    parts: tuple[Part, ...]

    @property
    def text(self) -> str:
        return "".join(p["text"] for p in self.parts)


def lookup(document: Any, path: str) -> Any:
    """The value at a "/"-separated path (list items by their index); KeyError when absent."""
    value = document
    for key in path.split("/"):
        if isinstance(value, list | tuple):
            value = value[int(key)]
        elif isinstance(value, Mapping):
            value = value[key]
        else:
            raise KeyError(path)
    return value


def derive(value: Any, of: str | None) -> Any:
    """The number a part states from its source value (`Caveat`)."""
    if of == OF_PERCENT:
        return 100.0 * float(value)
    if of == OF_HALF:
        return 0.5 * float(value)
    if of == OF_PERIOD_MS:
        return 1000.0 / float(value)
    if of == OF_COUNT:
        return len(value)
    return value


def num(document: Mapping[str, Any], source: str, path: str, of: str | None = None) -> Part:
    """A number of summary.json or manifest.json, tagged with its place."""
    part = {"text": _g(derive(lookup(document, path), of)), "source": source, "path": path}
    if of:
        part["of"] = of
    return part


def t(text: str) -> Part:
    return {"text": text}


def _caveat(key: str, *parts: Part | str) -> Caveat:
    return Caveat(key, tuple(t(p) if isinstance(p, str) else p for p in parts))


def _eq(summary: Mapping[str, Any], name: str) -> Mapping[str, Any]:
    value = (summary.get("equipages") or {}).get(name)
    return value if isinstance(value, Mapping) else {}


def _ci(value: Any) -> tuple[float | None, float | None]:
    if isinstance(value, Sequence) and not isinstance(value, str) and len(value) == 2:
        return _num(value[0]), _num(value[1])
    return None, None


def _paired_path(summary: Mapping[str, Any], eq: str, name: str) -> str:
    """Where summary.json holds `eq`'s paired figure `name` (named as at its top: risk_ratio,
    lowc_ratio_ci95, induced_nmac, ...): its top for the batch's equipped equipage,
    comparison/against_none for the others."""
    if eq == summary.get("equipped"):
        return name
    return f"comparison/against_none/{eq}/" + name.replace("risk_ratio", "nmac_ratio")


def _equipped(summary: Mapping[str, Any], equipped: str) -> list[tuple[str, str, str]]:
    """(equipage, caveat key suffix, how the text names it) of every equipped equipage flown,
    the batch's equipped one first; with one equipped equipage the text just says equipped."""
    flown = [str(e) for e in (summary.get("equipages") or {}) if e != BASELINE]
    order = ([equipped] if equipped in flown else []) + [e for e in flown if e != equipped]
    if len(order) == 1:
        return [(order[0], "", "")]
    return [(eq, "" if eq == equipped else f"/{eq}", f" ({eq})") for eq in order]


def _sampled(summary: Mapping[str, Any]) -> bool:
    return summary.get("sampled") is not False


def _lowc_caveats(summary: Mapping[str, Any], equipped: str, manifest: Manifest) -> list[Caveat]:
    out: list[Caveat] = []
    for eq, suffix, named in _equipped(summary, equipped):
        s, paired = _eq(summary, eq), against_baseline(summary, eq)
        n, k = int(s.get("n_analysed") or 0), int(s.get("n_lowc") or 0)
        if not (n and k / n >= LOWC_MOST):
            continue
        base = f"equipages/{eq}"
        parts: list[Part | str] = [f"The equipped ownship{named} lost well clear in "]
        parts += ["every one"] if k == n else [num(summary, "summary", f"{base}/n_lowc")]
        parts += [
            " of ",
            num(summary, "summary", f"{base}/n_analysed"),
            " encounters (P(LoWC) ",
            num(summary, "summary", f"{base}/p_lowc"),
            "): it keeps out of the NMAC volume far more often than out of the well-clear volume",
        ]
        w = "_weighted" if summary.get("weighted") else ""  # the airspace's, not the sample's
        ratio = _num(paired.get(f"lowc_ratio{w}"))
        _, high = _ci(paired.get(f"lowc_ratio{w}_ci95"))
        if ratio is not None:
            parts += [
                f"; the {'importance-weighted ' if w else ''}LoWC ratio is ",
                num(summary, "summary", _paired_path(summary, eq, f"lowc_ratio{w}")),
            ]
            if high is not None and high >= 1.0 and _sampled(summary):
                parts += [
                    " and its 95 % interval reaches ",
                    num(summary, "summary", _paired_path(summary, eq, f"lowc_ratio{w}_ci95/1")),
                    ": no measurable reduction",
                ]
        out.append(_caveat(f"equipped_lowc{suffix}", *parts, "."))
    base_s = _eq(summary, BASELINE)
    nb, kb = int(base_s.get("n_analysed") or 0), int(base_s.get("n_lowc") or 0)
    if nb and kb == nb:
        parts = [
            "Every one of the ",
            num(summary, "summary", f"equipages/{BASELINE}/n_analysed"),
            " unequipped runs lost well clear",
        ]
        (_, _), (wc_h, _) = volumes(manifest)
        hmd = _model_config(manifest).get("hmd_m")
        if isinstance(hmd, Sequence) and len(hmd) == 2 and (_num(hmd[1]) or 0) < wc_h:
            cfg = "spec/source/model/config/hmd_m"
            m = manifest.to_dict()
            parts += [
                ": the model's horizontal miss (",
                num(m, "manifest", f"{cfg}/0"),
                "\u2013",
                num(m, "manifest", f"{cfg}/1"),
                " m) lies inside the well-clear distance (",
                *_wc_parts(manifest)[:1],
                " m), so the encounters are losses of well clear by construction",
            ]
        out.append(_caveat("unequipped_lowc", *parts, "."))
    return out


def _wc_parts(manifest: Manifest) -> list[Part]:
    """The well-clear volume's radius and half-height as the batch measured them (the first
    encounter file's, the model's, or encounters.types' default), tagged."""
    m = manifest.to_dict()
    for where in (
        "spec/source/encounters/0/well_clear",
        "spec/source/model/well_clear",
        "spec/source/model/config/well_clear",
    ):
        try:
            lookup(m, where)
        except (KeyError, IndexError, ValueError):
            continue
        return [
            num(m, "manifest", f"{where}/horizontal_m"),
            num(m, "manifest", f"{where}/vertical_m"),
        ]
    _, (wc_h, wc_v) = volumes(manifest)
    return [
        {"text": _g(wc_h), "source": "constant", "path": "WELL_CLEAR_VOLUME/horizontal_m"},
        {"text": _g(wc_v), "source": "constant", "path": "WELL_CLEAR_VOLUME/vertical_m"},
    ]


def _no_nmac_parts(summary: Mapping[str, Any], eq: str, named: str) -> list[Part | str]:
    w = "_weighted" if summary.get("weighted") else ""
    paired = against_baseline(summary, eq)
    _, high = _ci(paired.get(f"risk_ratio{w}_ci95"))
    n = num(summary, "summary", f"equipages/{eq}/n_analysed")
    parts: list[Part | str] = [f"No equipped NMAC{named} in ", n, " encounters"]
    if not _sampled(summary):
        return [*parts, " (counts over these encounter files: no bound on a population)."]
    hi_path = _paired_path(summary, eq, f"risk_ratio{w}_ci95/1")
    zero: Part | str = (
        "0"
        if paired.get(f"risk_ratio{w}") is None
        else num(summary, "summary", _paired_path(summary, eq, f"risk_ratio{w}"))
    )
    name = "importance-weighted NMAC ratio" if w else "NMAC ratio"
    if high is not None and high < 1.0:
        parts += [
            f": the {name}'s 95 % upper bound ",
            num(summary, "summary", hi_path),
            " is the statement, not its ",
            zero,
            " (the equipage leaves at most ",
            num(summary, "summary", hi_path, OF_PERCENT),
            " % of the unequipped NMAC risk",
            " in the airspace the model stands for" if w else "",
            ", at 95 % confidence)",
        ]
    elif high is not None:
        parts += [
            f": the {name}'s 95 % upper bound ",
            num(summary, "summary", hi_path),
            " is the statement, not its ",
            zero,
            ": too few encounters to tell whether the equipage reduces the NMAC risk at all",
        ]
    elif paired.get(f"risk_ratio{w}") is None:
        parts += [f": the {name} is undefined (no unequipped NMAC either)"]
    else:
        parts += [
            f": the {name} is ",
            zero,
            " and its upper bound is unbounded: too few encounters",
        ]
    p_path = f"equipages/{eq}/p_nmac{w}_ci95"
    if _ci(_eq(summary, eq).get(f"p_nmac{w}_ci95"))[1] is not None:
        parts += [
            f"; equipped P(NMAC){', importance-weighted,' if w else ''} up to ",
            num(summary, "summary", f"{p_path}/1"),
            " is not excluded",
        ]
    return [*parts, "."]


def _nmac_caveats(summary: Mapping[str, Any], equipped: str) -> list[Caveat]:
    out: list[Caveat] = []
    base = _eq(summary, BASELINE)
    if not base:
        return out
    for eq, suffix, named in _equipped(summary, equipped):
        s, paired = _eq(summary, eq), against_baseline(summary, eq)
        if int(s.get("n_analysed") or 0) and int(s.get("n_nmac") or 0) == 0:
            out.append(_caveat(f"no_equipped_nmac{suffix}", *_no_nmac_parts(summary, eq, named)))
        for metric, name in (("nmac", "NMAC"), ("lowc", "loss of well clear")):
            induced = int(paired.get(f"induced_{metric}") or 0)
            if induced:
                plural = "s" if induced > 1 and metric == "nmac" else ""
                out.append(
                    _caveat(
                        f"induced_{metric}{suffix}",
                        f"The equipage{named} induced ",
                        num(summary, "summary", _paired_path(summary, eq, f"induced_{metric}")),
                        f" {name}{plural} in encounters that had none unequipped.",
                    )
                )
    if int(base.get("n_nmac") or 0) == 0 and int(base.get("n_analysed") or 0):
        out.append(
            _caveat(
                "no_unequipped_nmac",
                "No unequipped NMAC: the encounters are too benign to measure the "
                "NMAC ratio (undefined).",
            )
        )
    return out


def _weight_caveat(summary: Mapping[str, Any]) -> list[Caveat]:
    if not summary.get("weighted"):
        return []
    size: list[Part | str] = ["unknown"]
    if _num(summary.get("n_effective")) is not None:
        size = [
            num(summary, "summary", "n_effective"),
            " (of ",
            num(summary, "summary", "n_analysed"),
            " encounters analysed)",
        ]
    return [
        _caveat(
            "weighted",
            "Importance-weighted batch: the effective sample size is ",
            *size,
            "; the importance-weighted rows estimate the model's distribution "
            "(the airspace it stands for), the rows over this sample describe the "
            "sample drawn.",
        )
    ]


def _files_caveat(summary: Mapping[str, Any], manifest: Manifest) -> list[Caveat]:
    if _sampled(summary):
        return []
    m = manifest.to_dict()
    plural = "s" if len(manifest.spec.source.files) != 1 else ""
    return [
        _caveat(
            "files",
            "A batch of ",
            num(m, "manifest", "spec/source/files", OF_COUNT),
            f" chosen encounter file{plural}, not a random sample of a model: its "
            "figures are counts over these files, with no interval and no claim about "
            "any population of encounters.",
        )
    ]


def _incomplete_caveat(summary: Mapping[str, Any], manifest: Manifest) -> list[Caveat]:
    flown, asked = int(summary.get("n_encounters") or 0), manifest.spec.n
    if flown >= asked or not flown:  # none flown: the page's notice says so
        return []
    return [
        _caveat(
            "incomplete",
            "Incomplete batch: ",
            num(summary, "summary", "n_encounters"),
            " of the ",
            num(manifest.to_dict(), "manifest", "spec/n"),
            " encounters asked for were flown (the batch stopped early; resumed in the "
            "same folder with the same arguments, it flies the rest): every figure is "
            "over those flown only.",
        )
    ]


def _failure_caveat(summary: Mapping[str, Any]) -> list[Caveat]:
    if not int(summary.get("failed") or 0):
        return []
    statuses: list[Part | str] = []
    for i, k in enumerate(sorted(summary.get("failed_by_status") or {})):
        statuses += [", " if i else "", f"{k} ", num(summary, "summary", f"failed_by_status/{k}")]
    return [
        _caveat(
            "failed",
            num(summary, "summary", "failed"),
            " run(s) failed (",
            *statuses,
            ") and are excluded with their ",
            num(summary, "summary", "failed_encounters"),
            " encounter(s) from every statistic (paired analysis); the failures table lists them.",
        )
    ]


def _volume_parts(manifest: Manifest, eq: str) -> list[Part | str]:
    """An equipage's volume in words, its numbers tagged: recorded (manifest volumes) or,
    for a manifest written before it recorded them, its settings through planner.volumes."""
    m = manifest.to_dict()
    kind, _, _ = flown_volume(manifest, eq) or ("", 0.0, 0.0)
    if eq in manifest.volumes:
        radius, half = (
            num(m, "manifest", f"volumes/{eq}/radius_m"),
            num(m, "manifest", f"volumes/{eq}/half_height_m"),
        )
    else:
        key = f"spec/loop/{PLANNERS[eq][1]}"
        if kind == "planning":
            radius, half = (
                num(m, "manifest", f"{key}/d_s"),
                num(m, "manifest", f"{key}/h_s", OF_HALF),
            )
        else:
            radius, half = (
                num(m, "manifest", f"{key}/protected_horizontal_m"),
                num(m, "manifest", f"{key}/protected_vertical_m"),
            )
    return [f"{kind} volume radius ", radius, " m, \u00b1", half, " m vertically"]


def _volume_caveats(manifest: Manifest) -> list[Caveat]:
    """An equipage whose protected volume is smaller than well clear's does not try to keep
    well clear: say so, naming both volumes and where the one is smaller."""
    _, (wc_h, wc_v) = volumes(manifest)
    out = []
    for eq in manifest.spec.equipages:
        volume = flown_volume(manifest, eq) if eq != BASELINE else None
        if volume is None:
            continue
        _, radius, half = volume
        smaller = [
            w for w, flown, wc in (("radius", radius, wc_h), ("height", half, wc_v)) if flown < wc
        ]
        if smaller:
            wc = _wc_parts(manifest)
            out.append(
                _caveat(
                    f"volume/{eq}",
                    f"{eq!r} protects a ",
                    *_volume_parts(manifest, eq),
                    ", smaller than the well-clear volume (radius ",
                    wc[0],
                    " m, \u00b1",
                    wc[1],
                    f" m) in {' and '.join(smaller)}: it does not try to keep well clear.",
                )
            )
    return out


def _ideal_caveat(manifest: Manifest) -> list[Caveat]:
    truth = is_truth(manifest.spec.loop)
    calm = air(manifest)[1]
    if truth and calm:
        return [
            _caveat(
                "ideal",
                "Flown with perfect surveillance (truth) in calm air: sensor "
                "noise, latency, dropouts, wind and turbulence would all "
                "make the figures worse.",
            )
        ]
    return []


def _latency_caveat(
    summary: Mapping[str, Any], equipped: str, budget_ms: float, manifest: Manifest
) -> list[Caveat]:
    worst = _num((_eq(summary, equipped).get("latency_ms") or {}).get("max"))
    if worst is None or worst <= budget_ms:
        return []
    m = manifest.to_dict()
    try:
        budget = num(m, "manifest", "spec/loop/surveillance/rate_hz", OF_PERIOD_MS)
    except KeyError:
        budget = {"text": _g(budget_ms), "source": "constant", "path": "DEFAULT_BUDGET_MS"}
    return [
        _caveat(
            "latency",
            "The worst planning cycle took ",
            num(summary, "summary", f"equipages/{equipped}/latency_ms/max"),
            " ms, over the ",
            budget,
            " ms budget of one surveillance period.",
        )
    ]


def caveats(
    manifest: Manifest, summary: Mapping[str, Any], equipped: str, budget_ms: float
) -> list[Caveat]:
    """The warnings the batch's own numbers raise, most important first."""
    first = [*_incomplete_caveat(summary, manifest), *_files_caveat(summary, manifest)]
    if not summary.get("n_analysed"):
        return [*first, *_failure_caveat(summary)]
    return [
        *first,
        *_lowc_caveats(summary, equipped, manifest),
        *_volume_caveats(manifest),
        *_nmac_caveats(summary, equipped),
        *_weight_caveat(summary),
        *_failure_caveat(summary),
        *_ideal_caveat(manifest),
        *_latency_caveat(summary, equipped, budget_ms, manifest),
    ]
