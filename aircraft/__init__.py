"""JSBSim data for the ownship: models, engines and autopilot systems as XML."""

from pathlib import Path

AIRCRAFT_DIR = Path(__file__).resolve().parent

__all__ = ["AIRCRAFT_DIR"]
