"""The error budget: each candidate JSBSim rate and integrator set flown against a reference
flight (1 kHz, JSBSim's most accurate integrators), on the same encounters, equipages and
seeds; a table of the largest errors and whether each candidate meets the budget.

    python benchmarks/error_budget.py --aircraft aerosonde --set library --equipage none
    python benchmarks/error_budget.py --aircraft x8 --set library --set default:50:5 \\
        --set mitll:50:5 --equipage none,local-level,mvp --rates 20,40,60,120 --json out.json

The budget (issue 26, docs/error-budget.md), per flight against its reference:
  - the ownship's position within 1 m at each intruder's closest approach (the reference's
    time of the minimum horizontal separation), and within 3 m over the whole flight (every
    recorded instant, 10 Hz, both flights still flying);
  - the minimum separation (horizontal, as the rows report it, and 3-D) within 0.5 m;
  - the NMAC and loss-of-well-clear verdicts, and the status, identical.
A candidate meets the budget when every flight does. Its cost is JSBSim steps per simulated
second (the rate: the integrators cost the same step, FGPropagate being ~10 % of one). The
choice is the cheapest candidate that meets the budget, the smallest error breaking a tie.

Encounter sets (--set, repeatable): "library" (encounters/library/*.toml, run seed 0), or
MODEL:N:SEED, encounters 0..N-1 of `wellclear batch --model MODEL --seed SEED` with the run
seeds that batch gives them (harness.batch.runner.encounter_seeds).
Candidates: --rates (Hz; each must be a multiple of the 20 Hz guidance rate) times
--integrators (named sets of the four JSBSim integrators, INTEGRATOR_SETS).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import platform
import subprocess
import sys
import time
from collections.abc import Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
LIBRARY = ROOT / "encounters" / "library"

# The budget, metres (issue 26).
POSITION_AT_CPA_M = 1.0
POSITION_M = 3.0
MIN_SEPARATION_M = 0.5

# Four JSBSim integrators (aircraft.data.INTEGRATOR_KEYS order: rate rotational, rate
# translational, position rotational, position translational; FGPropagate's eIntegrateType).
INTEGRATOR_SETS: dict[str, tuple[int, int, int, int]] = {
    "jsbsim": (1, 3, 1, 4),  # JSBSim's defaults: Euler, AB2, Euler, AB3
    "trapezoidal": (2, 2, 2, 2),
    "ab2": (3, 3, 3, 3),
    "ab3": (4, 4, 4, 4),
    "ab4": (5, 5, 5, 5),
    "ab2-buss2": (3, 3, 7, 3),
    "ab3-buss2": (4, 4, 7, 4),
    "ab5": (9, 9, 9, 9),
}
REFERENCE_RATE_HZ = 1000.0
REFERENCE_INTEGRATORS = "ab5"


def codes(integrators: str) -> tuple[int, int, int, int]:
    """The four integrator codes of a named set, or of "a,b,c,d"."""
    if integrators in INTEGRATOR_SETS:
        return INTEGRATOR_SETS[integrators]
    a, b, c, d = (int(v) for v in integrators.split(","))
    return a, b, c, d


class Setting(NamedTuple):
    """A JSBSim rate (Hz) and integrators (a set's name, or "a,b,c,d")."""

    rate_hz: float
    integrators: str

    @property
    def label(self) -> str:
        return f"{self.rate_hz:g} Hz {self.integrators}"


class Case(NamedTuple):
    """One flight to compare: an encounter (a library file or a model draw), an equipage."""

    source: str  # "library" or the model's name
    key: str  # the library file's path, or "SEED:INDEX"
    run_seed: int
    equipage: str


class Flight(NamedTuple):
    """What the budget compares of one flight."""

    status: str
    t_s: np.ndarray
    own_ned: np.ndarray
    intruder_ned: tuple[np.ndarray, ...]
    min_horizontal_m: tuple[float, ...]
    t_min_s: tuple[float, ...]
    nmac: bool | None
    lowc: bool | None
    steps: int


def cases(sets: Sequence[str], equipages: Sequence[str]) -> list[Case]:
    """The sets' cases, taken in turn from each set (so that a run cut short, its --log, has
    flown some of every set)."""
    per_set: list[list[Case]] = []
    for text in sets:
        if text == "library":
            found = [
                Case("library", str(p), 0, e)
                for p in sorted(LIBRARY.glob("*.toml"))
                for e in equipages
            ]
        else:
            from harness.batch.runner import encounter_seeds

            model, n, seed = _model_set(text)
            found = [
                Case(model, f"{seed}:{i}", encounter_seeds(seed, i)[1], e)
                for i in range(n)
                for e in equipages
            ]
        per_set.append(found)
    longest = max((len(f) for f in per_set), default=0)
    return [f[i] for i in range(longest) for f in per_set if i < len(f)]


def _model_set(text: str) -> tuple[str, int, int]:
    parts = text.split(":")
    if len(parts) != 3 or not parts[1].isdigit() or not parts[2].isdigit():
        raise ValueError(f"--set {text!r}: expected library or MODEL:N:SEED")
    return parts[0], int(parts[1]), int(parts[2])


def _encounter(case: Case) -> Any:
    if case.source == "library":
        import encounters

        return encounters.load(case.key)
    from encounters.random_model import sample

    seed, index = (int(v) for v in case.key.split(":"))
    return sample(seed, index, case.source)


def fly(case: Case, aircraft: str, setting: Setting) -> Flight:
    """The case flown with the aircraft at `setting` (its aircraft.toml's [flight] replaced)."""
    from aircraft.data import load_aircraft
    from harness.flight.config import LoopConfig
    from harness.flight.loop import run_encounter

    data = load_aircraft(aircraft)
    flight = dataclasses.replace(
        data.flight, rate_hz=setting.rate_hz, integrators=codes(setting.integrators), measured=None
    )
    cfg = LoopConfig(aircraft=dataclasses.replace(data, flight=flight))
    enc = _encounter(case)
    result = run_encounter(enc, case.equipage, cfg, seed=case.run_seed)
    traj = result.trajectory
    own = traj[traj["object"] == "ownship"]
    cols = ["north_m", "east_m", "down_m"]
    intruders = tuple(traj[traj["object"] == str(s.id)][cols].to_numpy() for s in enc.intruders)
    return Flight(
        status=result.status,
        t_s=own["t_s"].to_numpy(),
        own_ned=own[cols].to_numpy(),
        intruder_ned=intruders,
        min_horizontal_m=tuple(m.min_horizontal_m for m in result.intruders),
        t_min_s=tuple(m.t_min_s for m in result.intruders),
        nmac=result.nmac,
        lowc=result.lowc,
        steps=round(result.sim_time_s * setting.rate_hz),
    )


class Errors(NamedTuple):
    """One candidate flight against its reference (m; verdict: NMAC, LoWC and status agree)."""

    position_at_cpa_m: float
    position_m: float
    min_separation_m: float
    verdict_same: bool


def compare(ref: Flight, cand: Flight) -> Errors:
    n = min(len(ref.t_s), len(cand.t_s))
    if n == 0:
        return Errors(math.inf, math.inf, math.inf, ref.status == cand.status)
    if not np.allclose(ref.t_s[:n], cand.t_s[:n], atol=1e-6):
        raise RuntimeError("the two flights were recorded at different instants")
    diff = np.linalg.norm(ref.own_ned[:n] - cand.own_ned[:n], axis=1)
    at_cpa = 0.0
    for t_min in ref.t_min_s:
        if math.isfinite(t_min):
            i = int(np.argmin(np.abs(ref.t_s - t_min)))
            at_cpa = max(at_cpa, float(diff[i]) if i < n else math.inf)
    sep = 0.0
    for k, (h_ref, h_cand) in enumerate(
        zip(ref.min_horizontal_m, cand.min_horizontal_m, strict=True)
    ):
        d3_ref = np.linalg.norm(ref.own_ned - ref.intruder_ned[k], axis=1).min()
        d3_cand = np.linalg.norm(cand.own_ned - cand.intruder_ned[k], axis=1).min()
        sep = max(sep, abs(h_ref - h_cand), abs(float(d3_ref - d3_cand)))
    same = (ref.status, ref.nmac, ref.lowc) == (cand.status, cand.nmac, cand.lowc)
    return Errors(at_cpa, float(diff.max()), sep, same)


def meets(e: Errors) -> bool:
    return (
        e.position_at_cpa_m <= POSITION_AT_CPA_M
        and e.position_m <= POSITION_M
        and e.min_separation_m <= MIN_SEPARATION_M
        and e.verdict_same
    )


def _job(args: tuple[Case, str, Setting, tuple[Setting, ...]]) -> dict[str, Any]:
    case, aircraft, reference, candidates = args
    start = time.perf_counter()
    ref = fly(case, aircraft, reference)
    ref_s = time.perf_counter() - start
    out: dict[str, Any] = {
        "case": case._asdict(),
        "ref_status": ref.status,
        "ref_nmac": ref.nmac,
        "ref_lowc": ref.lowc,
        "ref_wall_s": ref_s,
        "candidates": {},
    }
    for setting in candidates:
        start = time.perf_counter()
        cand = fly(case, aircraft, setting)
        wall = time.perf_counter() - start
        out["candidates"][setting.label] = {
            **compare(ref, cand)._asdict(),
            "wall_s": wall,
            "steps": cand.steps,
            "status": cand.status,
        }
    return out


def run(
    cases_: Sequence[Case],
    aircraft: str,
    reference: Setting,
    candidates: Sequence[Setting],
    workers: int,
    progress: bool = False,
    log: Path | None = None,
) -> list[dict[str, Any]]:
    """Each case's flights compared (in the cases' order); with `log`, each case's record is
    appended to it as a JSON line as soon as it is flown."""
    jobs = [(c, aircraft, reference, tuple(candidates)) for c in cases_]
    results: list[dict[str, Any]] = []
    with ProcessPoolExecutor(workers) if workers > 1 else _Serial() as pool:
        for i, result in enumerate(pool.map(_job, jobs)):
            results.append(result)
            if log is not None:
                with log.open("a") as f:
                    f.write(json.dumps(result, default=str) + "\n")
            if progress:
                print(f"  {i + 1}/{len(jobs)}", file=sys.stderr, flush=True)
    return results


class _Serial:
    """map() in this process (the pool's interface, for --workers 1)."""

    def __enter__(self) -> _Serial:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def map(self, fn: Any, items: Iterable[Any]) -> Iterable[Any]:
        return map(fn, items)


def summarize(
    results: Iterable[dict[str, Any]],
    candidates: Sequence[Setting],
    equipages: Sequence[str] | None = None,
) -> list[dict[str, Any]]:
    """Per candidate: the largest errors over the flights (of `equipages` only, when given),
    the verdicts that differ, whether it meets the budget, its JSBSim steps per simulated
    second."""
    results = [r for r in results if equipages is None or r["case"]["equipage"] in equipages]
    rows = []
    for setting in candidates:
        per = [r["candidates"][setting.label] for r in results]
        errors = [
            Errors(
                p["position_at_cpa_m"], p["position_m"], p["min_separation_m"], p["verdict_same"]
            )
            for p in per
        ]
        worst = {
            f: max(getattr(e, f) for e in errors)
            for f in ("position_at_cpa_m", "position_m", "min_separation_m")
        }
        differ = [r["case"] for r, e in zip(results, errors, strict=True) if not e.verdict_same]
        rows.append(
            {
                "rate_hz": setting.rate_hz,
                "integrators": setting.integrators,
                "integrator_codes": list(codes(setting.integrators)),
                "steps_per_sim_s": setting.rate_hz,
                "flights": len(per),
                **worst,
                "verdicts_differing": len(differ),
                "differing": differ,
                "flights_over_budget": sum(not meets(e) for e in errors),
                "meets_budget": all(meets(e) for e in errors),
                "wall_s": sum(p["wall_s"] for p in per),
            }
        )
    return rows


def choose(
    rows: Sequence[dict[str, Any]], verdicts: Sequence[dict[str, Any]] | None = None
) -> dict[str, Any] | None:
    """The cheapest candidate meeting the budget in `rows` (fewest steps per simulated
    second), and with no verdict differing in `verdicts` (the same candidates' rows over more
    flights) when given; then the smallest error relative to the budget."""
    same = {
        (r["rate_hz"], r["integrators"]) for r in (verdicts or rows) if r["verdicts_differing"] == 0
    }
    ok = [r for r in rows if r["meets_budget"] and (r["rate_hz"], r["integrators"]) in same]
    if not ok:
        return None
    return min(
        ok,
        key=lambda r: (
            r["steps_per_sim_s"],
            max(
                r["position_at_cpa_m"] / POSITION_AT_CPA_M,
                r["position_m"] / POSITION_M,
                r["min_separation_m"] / MIN_SEPARATION_M,
            ),
        ),
    )


def _parse_rates(text: str) -> list[float]:
    rates = [float(v) for v in text.split(",") if v]
    for r in rates:
        if not math.isfinite(r) or r <= 0 or abs(r / 20.0 - round(r / 20.0)) > 1e-9:
            raise argparse.ArgumentTypeError(f"{r:g} Hz is not a multiple of 20 Hz")
    return rates


def _parse_sets(text: str) -> list[str]:
    parts = text.split(",")
    if "/" in text:
        names = [v for v in text.split("/") if v]
    elif len(parts) == 4 and all(v.strip().isdigit() for v in parts):
        names = [text]
    else:
        names = [v for v in parts if v]
    for n in names:
        try:
            codes(n)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{n!r}: not one of {', '.join(INTEGRATOR_SETS)}, nor four codes a,b,c,d"
            ) from None
    return names


def _commit() -> str:
    try:
        return subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            cwd=ROOT,
            text=True,
            capture_output=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _loadavg() -> str:
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "n/a"


def _print_rows(rows: Sequence[dict[str, Any]]) -> None:
    print(
        f"{'rate Hz':>8} {'integrators':<12} {'pos@CPA m':>10} {'pos m':>8} "
        f"{'min sep m':>10} {'verdicts':>9} {'over':>5}  budget"
    )
    for r in rows:
        print(
            f"{r['rate_hz']:>8g} {r['integrators']:<12} {r['position_at_cpa_m']:>10.3f} "
            f"{r['position_m']:>8.3f} {r['min_separation_m']:>10.3f} "
            f"{r['verdicts_differing']:>9d} {r['flights_over_budget']:>5d}  "
            f"{'meets' if r['meets_budget'] else 'fails'}"
        )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0] if __doc__ else None,
        epilog="Integrator sets: " + "; ".join(f"{k} = {v}" for k, v in INTEGRATOR_SETS.items()),
    )
    parser.add_argument("--aircraft", default="aerosonde", help="a shipped name or a folder")
    parser.add_argument(
        "--set",
        action="append",
        dest="sets",
        metavar="SET",
        help="library, or MODEL:N:SEED (repeatable; default library)",
    )
    parser.add_argument(
        "--equipage", default="none", help="comma-separated equipages (default none)"
    )
    parser.add_argument(
        "--rates",
        type=_parse_rates,
        default=[20.0, 40.0, 60.0, 120.0],
        help="candidate rates, Hz, multiples of 20 (default 20,40,60,120)",
    )
    parser.add_argument(
        "--candidate",
        action="append",
        default=[],
        metavar="HZ:SET",
        help="a candidate more (repeatable): a rate and an integrator set",
    )
    parser.add_argument(
        "--integrators",
        type=_parse_sets,
        default=["jsbsim", "ab2", "ab3"],
        help="candidate integrator sets, comma-separated names (default "
        "jsbsim,ab2,ab3), or codes a,b,c,d separated by /",
    )
    parser.add_argument(
        "--reference-rate",
        type=_parse_rates,
        default=[REFERENCE_RATE_HZ],
        help="the reference's rate, Hz",
    )
    parser.add_argument(
        "--reference-integrators", type=_parse_sets, default=[REFERENCE_INTEGRATORS]
    )
    parser.add_argument(
        "--budget-equipage",
        dest="budget_equipages",
        type=lambda t: [v for v in t.split(",") if v],
        help="choose by the position and separation budget "
        "on these equipages' flights only (the verdicts on every flight)",
    )
    parser.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    parser.add_argument(
        "--json", type=Path, help="write the per-flight results and the table here (a new file)"
    )
    parser.add_argument(
        "--log",
        type=Path,
        help="append each flight's comparison here as a JSON line as it is flown (a new file)",
    )
    parser.add_argument("--progress", action="store_true")
    args = parser.parse_args(argv)
    for given in (args.json, args.log):
        if given is not None and given.exists():
            parser.error(f"{given}: exists (give a new file)")
    if len(args.reference_rate) != 1 or len(args.reference_integrators) != 1:
        parser.error("one reference rate and one reference integrator set")
    from aircraft.data import AircraftFileError, load_aircraft

    try:
        data = load_aircraft(args.aircraft)
    except AircraftFileError as exc:
        print(f"error_budget: {exc}", file=sys.stderr)
        return 2
    equipages = [e for e in args.equipage.split(",") if e]
    try:
        todo = cases(args.sets or ["library"], equipages)
    except ValueError as exc:
        parser.error(str(exc))
    reference = Setting(args.reference_rate[0], args.reference_integrators[0])
    candidates = [Setting(r, i) for r in args.rates for i in args.integrators]
    for text in args.candidate:
        rate, _, name = text.partition(":")
        try:
            more = Setting(_parse_rates(rate)[0], _parse_sets(name)[0])
        except (argparse.ArgumentTypeError, ValueError, IndexError) as exc:
            parser.error(f"--candidate {text!r}: {exc}")
        if more not in candidates:
            candidates.append(more)
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    load0 = _loadavg()
    wall0 = time.perf_counter()
    results = run(todo, data.source, reference, candidates, args.workers, args.progress, args.log)
    rows = summarize(results, candidates)
    scoped = summarize(results, candidates, args.budget_equipages)
    chosen = choose(scoped, rows) if args.budget_equipages else choose(rows)
    meta = {
        "aircraft": data.name,
        "source": data.source,
        "sha256": data.sha256,
        "reference": reference.label,
        "sets": args.sets or ["library"],
        "equipages": equipages,
        "flights_per_candidate": len(todo),
        "date": started,
        "commit": _commit(),
        "load_start": load0,
        "load_end": _loadavg(),
        "wall_s": round(time.perf_counter() - wall0, 1),
        "workers": args.workers,
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
    }
    print(
        f"error budget: {data.name} against {reference.label}; {len(todo)} flights per "
        f"candidate ({', '.join(meta['sets'])}; {', '.join(equipages)}); {started}, "
        f"commit {meta['commit']}, load {load0} -> {meta['load_end']}"
    )
    _print_rows(rows)
    if args.budget_equipages:
        print(
            f"the position and separation budget on {', '.join(args.budget_equipages)} "
            "alone (the verdicts on every flight):"
        )
        _print_rows(scoped)
    if chosen is None:
        print("choice: no candidate meets the budget")
    else:
        print(
            f"choice: {chosen['rate_hz']:g} Hz {chosen['integrators']} "
            f"{tuple(chosen['integrator_codes'])}: {chosen['steps_per_sim_s']:g} JSBSim "
            "steps per simulated second"
        )
    if args.json is not None:
        args.json.write_text(
            json.dumps(
                {
                    "meta": meta,
                    "table": rows,
                    "scoped": scoped,
                    "choice": chosen,
                    "flights": results,
                },
                indent=1,
                default=str,
            )
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
