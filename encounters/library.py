"""The encounter library: canonical geometries and the paper's scenario, as TOML files."""

from __future__ import annotations

from pathlib import Path

LIBRARY_DIR = Path(__file__).resolve().parent / "library"


def library_files() -> list[Path]:
    """encounters/library/*.toml, sorted by name."""
    return sorted(LIBRARY_DIR.glob("*.toml"))


def library_file(name: str) -> Path:
    """The library file for a name ("head-on" or "head-on.toml")."""
    stem = name.removesuffix(".toml")
    path = LIBRARY_DIR / f"{stem}.toml"
    if not path.is_file():
        from encounters.errors import InputError

        known = ", ".join(p.stem for p in library_files())
        raise InputError(name, "<library>", f"no such library encounter (known: {known})")
    return path
