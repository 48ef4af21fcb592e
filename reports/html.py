"""report.html: one self-contained file (inline CSS, figures as base64 PNG, no script, no network).

Jinja2 renders it with autoescape on, so every string from an input file or a config (encounter
ids, error texts, commands, manifest values) reaches the page as text, never as markup.
"""

from __future__ import annotations

import base64
import io
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import jinja2
import pandas as pd
from matplotlib.figure import Figure

TEMPLATES_DIR = Path(__file__).parent / "templates"
# The headline table's background: the browser test looks for these pixels in the screenshot.
HEADLINE_RGB = (255, 236, 179)


def figure_data_uri(fig: Figure, dpi: int = 80) -> str:
    """A PNG data URI of a figure, to embed as <img src=...>."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, metadata={"Software": None})
    return "data:image/png;base64," + base64.b64encode(buffer.getvalue()).decode("ascii")


def counted(n: int, word: str) -> str:
    """ "1 point", "2 points": a count and its noun, plural but for one (word ends in no s)."""
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def format_value(value: Any) -> str:
    """A cell's text: counts as integers, other numbers to 4 significant digits, NaN as a dash."""
    if value is None:
        return "\u2013"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "\u2013"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        if value.is_integer() and abs(value) < 1e15:
            return str(int(value))
        if abs(value) >= 1000:
            return f"{value:.0f}"
        return f"{value:.4g}"
    try:
        if pd.isna(value):
            return "\u2013"
    except (TypeError, ValueError):
        pass
    if hasattr(value, "item"):
        return format_value(value.item())
    return str(value)


def format_interval(low: Any, high: Any) -> str:
    low_s, high_s = format_value(low), format_value(high)
    if low_s == "\u2013" and high_s == "\u2013":
        return "\u2013"
    return f"[{low_s}, {high_s}]"


def table_context(frame: pd.DataFrame, columns: Sequence[str] | None = None) -> dict[str, Any]:
    """A DataFrame as header and rows of formatted strings, for the template to escape."""
    cols = list(columns) if columns is not None else [str(c) for c in frame.columns]
    rows = [[format_value(row[c]) for c in cols] for _, row in frame.iterrows()]
    return {"columns": cols, "rows": rows}


def flatten(mapping: Any, prefix: str = "") -> list[tuple[str, str]]:
    """Nested dicts and lists as (dotted key, value text) pairs, for the manifest's full dump."""
    pairs: list[tuple[str, str]] = []
    if isinstance(mapping, Mapping):
        if not mapping and prefix:
            pairs.append((prefix, "{}"))
        for key, value in mapping.items():
            name = f"{prefix}.{key}" if prefix else str(key)
            pairs += flatten(value, name)
    elif isinstance(mapping, list | tuple) and any(isinstance(v, Mapping | list) for v in mapping):
        for i, value in enumerate(mapping):
            pairs += flatten(value, f"{prefix}[{i}]")
    elif isinstance(mapping, list | tuple):
        pairs.append((prefix, ", ".join(format_value(v) for v in mapping)))
    else:
        pairs.append((prefix, format_value(mapping)))
    return pairs


def environment() -> jinja2.Environment:
    """The Jinja2 environment: templates from reports/templates, autoescape always on."""
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATES_DIR)),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )


def render(context: Mapping[str, Any]) -> str:
    """report.html's text from the context `reports.build` assembles."""
    headline_rgb = "rgb({}, {}, {})".format(*HEADLINE_RGB)
    template = environment().get_template("report.html.j2")
    return template.render(**context, headline_rgb=headline_rgb)
