"""JSBSim data for the ownship (models and autopilot systems as XML) and the book's model it is
checked against (aircraft.book)."""

from pathlib import Path

AIRCRAFT_DIR = Path(__file__).resolve().parent

__all__ = ["AIRCRAFT_DIR"]
