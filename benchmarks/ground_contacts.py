"""Ground contacts: bare JSBSim steps per second of an aircraft with three skids, one, and none,
flown side by side; and whether the airborne flight differs.

    python benchmarks/ground_contacts.py --aircraft x8 --json

Each variant is a copy of the aircraft folder (in a temporary folder) whose model's
<ground_reactions> holds K of SKIDS (the Aerosonde's former nose and main skids; the shipped
models hold none: JSBSim needs the element, not a contact in it).
The variants are built like the Ownship (trim, autopilot engaged) at the aircraft's recorded
rate and stepped by the executive's `run()` alone in chunks, the order rotating every chunk so
that all see the same machine load; steps per second come from the median chunk in this
thread's CPU time (wall time beside it), the ratios from the median of the per-chunk ratios.
The variants' positions after the run are compared: a contact that never touches adds no
force, so they agree to the bit while airborne.
"""

from __future__ import annotations

import argparse
import json
import platform
import re
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import jsbsim

SKIDS = tuple(
    f"""<contact type="STRUCTURE" name="{name}">
      <location unit="M"> <x> {x} </x> <y> {y} </y> <z> -0.20 </z> </location>
      <static_friction> 0.8 </static_friction> <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 3000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 200 </damping_coeff>
    </contact>"""
    for name, x, y in (
        ("NOSE_SKID", -0.40, 0.0),
        ("LEFT_SKID", 0.05, -0.30),
        ("RIGHT_SKID", 0.05, 0.30),
    )
)


def variant(source: Path, folder: Path, keep: int) -> Path:
    """A copy of the aircraft folder `source` in `folder` whose model's ground reactions are
    the first `keep` of SKIDS (its own contacts removed)."""
    name = source.name
    dest = folder / f"contacts-{keep}" / name
    shutil.copytree(source, dest, ignore=shutil.ignore_patterns("__pycache__"))
    xml = dest / f"{name}.xml"
    text = re.sub(
        r"<ground_reactions>.*?</ground_reactions>",
        "<ground_reactions>" + "".join(SKIDS[:keep]) + "</ground_reactions>",
        xml.read_text(),
        count=1,
        flags=re.S,
    )
    xml.write_text(text)
    return dest


def measure(aircraft: str, chunks: int, chunk_s: float) -> dict[str, Any]:
    from aircraft.data import load_aircraft
    from harness.flight.ownship import Ownship

    data = load_aircraft(aircraft)
    keeps = [len(SKIDS), 1, 0]
    with tempfile.TemporaryDirectory() as tmp:
        ships = {
            k: Ownship(
                (0.0, 0.0, -200.0),
                0.0,
                data.envelope.cruise_airspeed_mps,
                aircraft=variant(data.folder, Path(tmp), k),
            )
            for k in keeps
        }
        units = {k: ship.get("gear/num-units") for k, ship in ships.items()}
        steps = max(1, round(chunk_s * data.flight.rate_hz))
        cpu: dict[int, list[float]] = {k: [] for k in keeps}
        wall: dict[int, list[float]] = {k: [] for k in keeps}
        for i in range(chunks):
            order = keeps[i % len(keeps) :] + keeps[: i % len(keeps)]
            for k in order:
                run = ships[k]._fdm.run
                w0, c0 = time.perf_counter(), time.thread_time()
                for _ in range(steps):
                    run()
                cpu[k].append(time.thread_time() - c0)
                wall[k].append(time.perf_counter() - w0)
        positions = {k: ships[k].state.position_ned for k in keeps}
        for ship in ships.values():
            ship.close()
    full = keeps[0]
    out: dict[str, Any] = {
        "benchmark": "ground_contacts",
        "aircraft": data.name,
        "rate_hz": data.flight.rate_hz,
        "steps_per_chunk": steps,
        "chunks": chunks,
        "sim_s_per_variant": chunks * chunk_s,
        "variants": {},
        "same_flight": all(positions[k] == positions[full] for k in keeps),
        "python": platform.python_version(),
        "jsbsim": jsbsim.__version__,
    }
    for k in keeps:
        out["variants"][str(k)] = {
            "contacts": int(units[k]),
            "cpu_steps_per_s": round(steps / statistics.median(cpu[k])),
            "wall_steps_per_s": round(steps / statistics.median(wall[k])),
            "cpu_speedup": round(
                statistics.median(a / b for a, b in zip(cpu[full], cpu[k], strict=True)), 4
            ),
        }
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--aircraft", default="aerosonde")
    parser.add_argument("--chunks", type=int, default=200, help="chunks per variant")
    parser.add_argument("--chunk-s", type=float, default=2.0, help="simulated s per chunk")
    parser.add_argument("--json", action="store_true", help="print one JSON line")
    args = parser.parse_args(argv)
    if args.chunks < 1 or args.chunk_s <= 0:
        parser.error("--chunks and --chunk-s must be positive")
    result = measure(args.aircraft, args.chunks, args.chunk_s)
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:>20}: {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
