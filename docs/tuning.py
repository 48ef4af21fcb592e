"""Fly the loop with changed settings and print what docs/tuning.md quotes.

    python docs/tuning.py                               # the library, the flown settings
    python docs/tuning.py --set d_s=152.4 --set h_s=61  # a smaller planning volume
    python docs/tuning.py --turbulence moderate --seeds 3
    python docs/tuning.py --noise --seeds 3             # 15 m, 1.5 m/s, 0.5 s, 10 % dropout
    python docs/tuning.py --sampled 300 --seed 1        # wellclear batch --n 300 --seed 1's

--set NAME=VALUE changes a planner parameter (harness.flight.config.LOOP_PLANNER_PARAMETERS)
or threat_hold_s, or fallback (none, or d_s x h_s pairs: fallback=200x80,152.4x61).
--equipage local-level-wc flies the well-clear configuration (--set then changes
LoopConfig.planner_wc and fallback its fallback volumes; with mvp or bands --set changes
their ResolutionConfig, e.g. --set protected_horizontal_m=660).
--threat-test cpa flies the CPA test alone (no entry test, no rejoin test). Only the equipped
runs are flown; the run seeds are those of `wellclear run --seed S` (library) and of
`wellclear batch --seed S` (sampled), so a row can be flown again with either.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import sys
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # a source checkout

import encounters  # noqa: E402
from encounters.random_model import sample  # noqa: E402
from harness.batch.runner import encounter_seeds  # noqa: E402
from harness.flight.config import LocalLevelSettings, LoopConfig, SurveillanceConfig  # noqa: E402
from harness.flight.loop import run_encounter  # noqa: E402
from harness.flight.planners import LocalLevelAvoidance  # noqa: E402
from planner import OwnshipState, ThreatReport, Track  # noqa: E402
from planner.avoidance import Avoidance, Vec3  # noqa: E402

NOISE = SurveillanceConfig(
    position_sigma_m=15.0, velocity_sigma_mps=1.5, latency_s=0.5, dropout_probability=0.1
)


class _CpaOnly(Avoidance):
    def _threats(
        self, own: OwnshipState, tracks: Sequence[Track], report: ThreatReport, w_f: Vec3
    ) -> Any:
        return report.is_threat


def _config(changes: Sequence[str], noise: bool, equipage: str = "local-level") -> LoopConfig:
    cfg = LoopConfig(surveillance=NOISE) if noise else LoopConfig()
    planner: dict[str, Any] = {}
    loop: dict[str, Any] = {}
    for change in changes:
        name, _, value = change.partition("=")
        if name == "fallback":
            pairs = [] if value == "none" else [p.split("x") for p in value.split(",")]
            loop["fallback_volumes_m"] = tuple((float(d), float(h)) for d, h in pairs)
        elif name == "threat_hold_s":
            loop[name] = float(value)
        elif name in ("m", "k"):
            planner[name] = int(value)
        elif name == "collision_check":
            planner[name] = value
        elif name == "psi_d_deg":
            planner["psi_d"] = math.radians(float(value))
        else:
            planner[name] = float(value)
    fallback = loop.pop("fallback_volumes_m", None)
    cfg = dataclasses.replace(cfg, **loop)
    if equipage == "mvp":  # ResolutionConfig fields
        mvp = cfg.settings("mvp")
        return cfg.with_settings(
            "mvp",
            dataclasses.replace(mvp, resolution=dataclasses.replace(mvp.resolution, **planner)),
        )
    if equipage == "bands":
        return cfg.with_settings("bands", dataclasses.replace(cfg.bands, **planner))
    own = cfg.settings(equipage)  # local-level or local-level-wc
    return cfg.with_settings(
        equipage,
        LocalLevelSettings(
            own.planner.replace(**planner), own.fallback_volumes_m if fallback is None else fallback
        ),
    )


def _fly(job: tuple[Any, int, LoopConfig, str, str]) -> dict[str, Any]:
    """Fly one encounter unequipped and equipped; the equipped run's figures, with the
    unequipped outcome beside them."""
    enc, seed, cfg, test, equipage = job
    bare = run_encounter(enc, "none", cfg, seed=seed)
    if test == "cpa":
        planner = LocalLevelAvoidance()
        planner.avoidance = _CpaOnly(cfg.planner, cfg.fallback_volumes_m, cfg.threat_hold_s)
        result = run_encounter(enc, planner, cfg, seed=seed)
    else:
        result = run_encounter(enc, equipage, cfg, seed=seed)
    row = result.to_frame().iloc[0]
    return {
        "id": enc.id,
        "seed": seed,
        "status": row.status,
        "nmac": _flag(row.nmac),
        "lowc": _flag(row.lowc),
        "bare_nmac": _flag(bare.to_frame().iloc[0].nmac),
        "bare_lowc": _flag(bare.to_frame().iloc[0].lowc),
        "margin": _nmac_margin(result.trajectory),
        "path": float(row.path_length_m),
        "extra": float(row.extra_path_m),
        "cycles": int(row.planner_cycles),
        "lost_mission": math.isfinite(bare.mission_complete_s)
        and not math.isfinite(result.mission_complete_s),
    }


def _flag(value: Any) -> bool:
    """A row's nullable flag (missing when the run failed) as a bool."""
    return False if pd.isna(value) else bool(value)


def _nmac_margin(trajectory: Any) -> float:
    """min over the records and intruders of max(horizontal / 152.4 m, vertical / 30.48 m),
    the NMAC volume (encounters.NMAC_VOLUME): below 1 is an NMAC, 1.5 means the closest pass
    was 1.5 times the NMAC volume away."""
    by = {
        name: g.sort_values("t_s")[["north_m", "east_m", "down_m"]].to_numpy()
        for name, g in trajectory.groupby("object")
    }
    own = by.pop("ownship")
    worst = math.inf
    for other in by.values():
        d = other - own
        ratio = np.maximum(
            np.hypot(d[:, 0], d[:, 1]) / encounters.NMAC_VOLUME.horizontal_m,
            np.abs(d[:, 2]) / encounters.NMAC_VOLUME.vertical_m,
        )
        worst = min(worst, float(ratio.min()))
    return worst


def _jobs(args: argparse.Namespace, cfg: LoopConfig) -> list[tuple[Any, int, LoopConfig, str, str]]:
    if args.sampled:
        out = []
        for i in range(args.first, args.first + args.sampled):
            _, run_seed = encounter_seeds(args.seed, i)
            enc = dataclasses.replace(sample(args.seed, i), id=f"{args.seed}/{i}")
            out.append((enc, run_seed, cfg, args.threat_test, args.equipage))
        return out
    out = []
    for path in encounters.library_files():
        enc = encounters.load(path)
        if args.turbulence:
            env = dataclasses.replace(enc.environment, turbulence=args.turbulence)
            enc = dataclasses.replace(enc, environment=env)
        out += [(enc, s, cfg, args.threat_test, args.equipage) for s in range(args.seeds)]
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--noise", action="store_true", help="noisy, late, dropping tracks")
    parser.add_argument("--turbulence", choices=["light", "moderate", "severe"], default=None)
    parser.add_argument("--seeds", type=int, default=1, help="library: run seeds 0..N-1")
    parser.add_argument("--sampled", type=int, default=0, help="fly N sampled encounters")
    parser.add_argument("--seed", type=int, default=1, help="the batch seed of --sampled")
    parser.add_argument("--first", type=int, default=0, help="the first sampled index")
    parser.add_argument("--threat-test", choices=["full", "cpa"], default="full")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument(
        "--equipage",
        default="local-level",
        choices=["local-level", "local-level-wc", "mvp", "bands"],
    )
    parser.add_argument("--rows", action="store_true", help="print every run")
    args = parser.parse_args(argv)
    cfg = _config(args.set, args.noise, args.equipage)
    jobs = _jobs(args, cfg)
    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as pool:
            rows = list(pool.map(_fly, jobs, chunksize=4))
    else:
        rows = [_fly(j) for j in jobs]
    if args.rows:
        for r in rows:
            print(
                f"{r['id']:<24} seed {r['seed']:>10}  {r['status']:<9} nmac {r['nmac']!s:<5}"
                f" (unequipped {r['bare_nmac']!s:<5}) margin {r['margin']:5.2f}"
                f"  path {r['path']:7.1f} m  cycles {r['cycles']:>3}"
            )
    ok = [r for r in rows if r["status"] == "ok"]
    nmacs = sorted(f"{r['id']} (seed {r['seed']})" for r in ok if r["nmac"])
    extra = [r["extra"] for r in ok if math.isfinite(r["extra"])]
    margins = sorted(r["margin"] for r in ok)
    lost = sorted({r["id"] for r in ok if r["lost_mission"]})
    print(
        f"equipage {args.equipage}; settings: {' '.join(args.set) or 'as flown'}"
        f"{' noise' if args.noise else ''}"
        f"{' turbulence ' + args.turbulence if args.turbulence else ''}"
        f"{' threat test ' + args.threat_test if args.threat_test != 'full' else ''}"
    )
    print(
        f"runs {len(rows)}, ok {len(ok)}; NMACs unequipped {sum(r['bare_nmac'] for r in ok)},"
        f" equipped {len(nmacs)}{': ' + ', '.join(nmacs) if nmacs else ''}; LoWC unequipped "
        f"{sum(r['bare_lowc'] for r in ok)}, equipped {sum(r['lowc'] for r in ok)}"
    )
    print(
        f"NMAC margin (closest pass / NMAC volume): min {margins[0]:.2f}, "
        f"5th percentile {float(np.percentile(margins, 5)):.2f}"
    )
    print(
        f"extra path m: mean {statistics.fmean(extra):.1f}, median "
        f"{statistics.median(extra):.1f}, p95 {float(np.percentile(extra, 95)):.1f}"
    )
    print(f"mission completed unequipped but not equipped: {len(lost)} {', '.join(lost)}")
    paper = [r for r in ok if r["id"] == "paper-three-intruders"]
    if paper:
        print(
            "paper-three-intruders path m: "
            + ", ".join(f"{r['path']:.1f} (seed {r['seed']})" for r in paper)
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
