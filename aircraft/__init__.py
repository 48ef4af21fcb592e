"""The ownship's aircraft, one folder each (its JSBSim model, its autopilot, aircraft.toml),
read by aircraft.data.load_aircraft. The published models they are checked against, rebuilt in
numpy, are test oracles (tests/aircraft/oracles)."""

from pathlib import Path

AIRCRAFT_DIR = Path(__file__).resolve().parent

__all__ = ["AIRCRAFT_DIR"]
