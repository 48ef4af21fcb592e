"""Encounters as data: types, the TOML format, the library and the random encounter model."""

from encounters.errors import InputError

__all__ = ["InputError"]
