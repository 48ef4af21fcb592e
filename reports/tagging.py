"""Numbers in the report's sentences, each tagged with the source value it states (a path in
summary.json or manifest.json, or a constant), so that the page carries where every number
comes from: `tag` and `num` mark a number, `plain` drops the marks, `parts_of` splits a text
into the page's parts.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from reports.html import format_value


def _num(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value) if math.isfinite(value) else None


def _g(value: Any) -> str:
    return format_value(value)


# A number in a text, tagged with its source value: START source SEP path SEP of MID text END
# (`tag`); `plain` drops the tags, `parts_of` splits a text into the page's parts.
START, SEP, MID, END = "\ue000", "\ue003", "\ue001", "\ue002"
Src = tuple[str, str]  # (file: "summary" | "manifest" | "constant", "/"-separated path)


def tag(text: str, src: Src | None, of: str = "") -> str:
    """text, tagged as the number at src (none: untagged)."""
    if src is None:
        return text
    return f"{START}{src[0]}{SEP}{src[1]}{SEP}{of}{MID}{text}{END}"


def num(value: Any, src: Src | None, of: str = "") -> str:
    return tag(_g(value), src, of)


def plain(text: str) -> str:
    out, rest = [], text
    while START in rest:
        before, _, tagged = rest.partition(START)
        inner, _, rest = tagged.partition(END)
        out += [before, inner.partition(MID)[2]]
    return "".join(out) + rest


def parts_of(text: str) -> list[dict[str, str]]:
    """A tagged text as parts: {"text"}, and for a number its "source", "path" ("of")."""
    parts: list[dict[str, str]] = []
    rest = text
    while START in rest:
        before, _, tagged = rest.partition(START)
        inner, _, rest = tagged.partition(END)
        head, _, shown = inner.partition(MID)
        source, path, of = head.split(SEP)
        if before:
            parts.append({"text": before})
        part = {"text": shown, "source": source, "path": path}
        if of:
            part["of"] = of
        parts.append(part)
    if rest:
        parts.append({"text": rest})
    return parts


def _at(src: Src | None, key: str | int) -> Src | None:
    return None if src is None else (src[0], f"{src[1]}/{key}")


def _range(pair: Any, unit: str, src: Src | None = None, of: str = "") -> str:
    """[lo, hi] as "lo-hi unit" (one value when lo == hi), tagged as src's items 0 and 1."""
    if isinstance(pair, Sequence) and not isinstance(pair, str) and len(pair) == 2:
        lo, hi = _num(pair[0]), _num(pair[1])
        if lo is not None and hi is not None:

            def show(v: float) -> str:
                return f"{v:.1f}" if of == "round1" else _g(v)

            if lo == hi:
                return f"{tag(show(lo), _at(src, 0), of)} {unit}"
            sep = " to " if lo < 0 else "\u2013"
            return f"{tag(show(lo), _at(src, 0), of)}{sep}{tag(show(hi), _at(src, 1), of)} {unit}"
    return "\u2013"


def _mapping(value: Any) -> Mapping[str, Any]:
    return value if isinstance(value, Mapping) else {}
