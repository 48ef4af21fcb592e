"""Writes docs/fidelity.md: the JSBSim Aerosonde against Beard & McLain's model (issue 14's table,
measured again), and the stored batch rows before and after the physics changed.

    python docs/fidelity.py            # figures and rows, ~1 min
    python docs/fidelity.py --readme   # and aircraft/README.md's figures section
    python docs/fidelity.py --main-job RUN_DIR   # and the main job's five equipages
    python docs/fidelity.py --before REV   # the rows' "before" from git revision REV

Every "wellclear" figure is measured in JSBSim here; every "book" figure is computed by
tests/aircraft/oracles/book.py (the book's equations, and the values of the authors' current
parameter file: App. E's with C_D_p 0.043, their 2025 correction of the printed 0) except the
+50 m step's (the book's chapter 6 autopilot flown independently: issue 26's figures, and issue
14's peak climb rate) and the course step's sideslip (issue 14's), which are marked so.
"""

from __future__ import annotations

import argparse
import io
import math
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import jsbsim
import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from aircraft import AIRCRAFT_DIR  # noqa: E402
from harness.flight import maneuvers  # noqa: E402
from harness.flight.ownship import Ownship  # noqa: E402
from tests.aircraft.oracles import book  # noqa: E402

FT = 0.3048
ALTITUDE_M = 200.0
BEFORE_REV = "b922ec8"  # the last commit with the old model (ixz +0.1204, 1100 W, 3 m/s)
ROWS = ("library-seed3.csv", "batch-n50-seed7.csv")
# the issue's wellclear column, measured on the old model
ISSUE_BEFORE = {
    "alpha22": 4.76,
    "elevator22": -12.39,
    "turn": 12.71,
    "climb": 5.80,
    "rise": 13.7,
    "peak": 3.8,
    "vmax": 38.9,
    "stall": 11.6,
    "rdot": -0.83,
    "beta90": 4.9,
}
# the book's chapter 6 successive-loop design on the +50 m step with the airframe's 7 m/s climb
# limit, flown independently (issue 26): 10-90 % rise and time to 90 %, ranges, s; issue 14's
# 4.45 s rise is not what that design gives. The peak climb rate and the sideslip are issue 14's.
BOOK_STEP_RISE_S, BOOK_STEP_T90_S = (5.0, 5.4), (6.1, 6.6)
BOOK_STEP_PEAK_MPS, BOOK_BETA90_DEG = 9.2, 2.9
# the authors' parameter files since their 2025 correction; App. E's printed table has 0
CD_P_CURRENT = 0.043


def load() -> jsbsim.FGFDMExec:
    return maneuvers.bare_model("aerosonde")


def max_level_speed() -> float:
    """Flown: the autopilot holds the altitude with an airspeed command it cannot reach, the
    throttle at its stop; the airspeed it settles at (level, m/s)."""
    ship = Ownship((0.0, 0.0, -ALTITUDE_M), 0.0, 28.0)
    ship.command(airspeed_mps=45.0)
    ship.run(150.0)
    assert ship.get("fcs/throttle-pos-norm") == 1.0
    assert abs(-ship.state.position_ned[2] - ALTITUDE_M) < 1.0
    return ship.state.airspeed_mps


def lift_maximum() -> float:
    fdm = load()
    best = -math.inf
    for alpha in np.arange(0.30, 0.50, 0.0025):
        fdm["ic/h-sl-ft"] = ALTITUDE_M / FT
        fdm["ic/vt-fps"] = 22.0 / FT
        fdm["ic/alpha-rad"] = float(alpha)
        fdm["fcs/elevator-cmd-norm"] = 0.0
        fdm.run_ic()
        best = max(
            best, fdm["forces/fwz-aero-lbs"] / (fdm["aero/qbar-psf"] * fdm["metrics/Sw-sqft"])
        )
    return float(best)


def turn_rate(airspeed_mps: float, bank_rad: float) -> tuple[float, float]:
    """(turn rate rad/s, mean sideslip rad) of the autopilot holding bank_rad."""
    ship = Ownship((0.0, 0.0, -ALTITUDE_M), 0.0, airspeed_mps)
    ship.set("ap/bank-limit-rad", bank_rad / 0.97)
    t, chi, beta = [], [], []
    for _ in range(250):
        ship.command(course_rad=ship.state.course_rad + math.pi / 2)
        ship.run(0.1)
        t.append(ship.state.time_s)
        chi.append(ship.state.course_rad)
        beta.append(ship.get("aero/beta-rad"))
    ta, ca = np.array(t), np.unwrap(np.array(chi))
    steady = ta >= 10.0
    return float(np.polyfit(ta[steady], ca[steady], 1)[0]), float(np.mean(np.array(beta)[steady]))


def altitude_step(turbulence: str | None = None) -> dict[str, float]:
    ship = Ownship((0.0, 0.0, -ALTITUDE_M), 0.0, 22.0, turbulence=turbulence)
    ship.command(altitude_m=ALTITUDE_M + 50.0)
    rows = []
    for _ in range(800):
        ship.run(0.05)
        s = ship.state
        rows.append((s.time_s, -s.position_ned[2], -s.velocity_ned[2], s.airspeed_mps))
    r = np.array(rows)
    h = (r[:, 1] - ALTITUDE_M) / 50.0
    t10, t90 = r[np.argmax(h >= 0.1), 0], r[np.argmax(h >= 0.9), 0]
    return {
        "rise": t90 - t10,
        "t90": t90,
        "overshoot": 100 * (h.max() - 1.0),
        "peak": r[:, 2].max(),
        "vmin": r[:, 3].min(),
        "vmax": r[:, 3].max(),
    }


def course_step_sideslip(aircraft_dir: Path = AIRCRAFT_DIR) -> float:
    """The sideslip's peak, deg, in a 90 deg course step at 22 m/s."""
    ship = Ownship((0.0, 0.0, -ALTITUDE_M), 0.0, 22.0, aircraft=aircraft_dir / "aerosonde")
    ship.command(course_rad=math.pi / 2)
    peak = 0.0
    for _ in range(400):
        ship.run(0.05)
        peak = max(peak, abs(ship.get("aero/beta-rad")))
    return math.degrees(peak)


def with_change(old: str, new: str) -> Path:
    """A copy of aircraft/ with one text of the model changed (for what-if flights)."""
    root = Path(tempfile.mkdtemp()) / "aircraft"
    shutil.copytree(AIRCRAFT_DIR, root, ignore=shutil.ignore_patterns("*.py", "__pycache__"))
    xml = root / "aerosonde" / "aerosonde.xml"
    text = xml.read_text()
    assert text.count(old) == 1, old
    xml.write_text(text.replace(old, new))
    return root


CN_P = "<value> -0.069 </value> <property> aero/bi2vel </property> <property> velocities/p-aero"
OLD_IXZ = '<ixz unit="KG*M2"> -0.1204 </ixz>'


def aileron_rdot() -> float:
    ship = Ownship((0.0, 0.0, -ALTITUDE_M), 0.0, 22.0)
    ship.set("ap/engage", 0.0)
    step = math.radians(5.0)
    ship.set(
        "fcs/aileron-cmd-norm",
        ship.get("fcs/aileron-cmd-norm") + step / ship.get("fcs/aileron-max-rad"),
    )
    ship.run(ship.dt_s)
    return ship.get("accelerations/rdot-rad_sec2")


def excess_power_climb() -> tuple[float, float, float, float]:
    """(climb m/s, drag N, full thrust N, shaft power at cruise W) at 22 m/s from the trim."""
    ship = Ownship((0.0, 0.0, -ALTITUDE_M), 0.0, 22.0)
    drag = ship.get("fcs/motor-thrust-n")
    shaft = ship.get("fcs/motor-torque-nm") * ship.get("fcs/motor-omega-rad_sec")
    ship.set("ap/engage", 0.0)
    ship.set("fcs/throttle-cmd-norm", 1.0)
    ship.run(ship.dt_s)
    full = ship.get("fcs/motor-thrust-n")
    return (full - drag) * 22.0 / (book.MASS_KG * book.G), drag, full, shaft


README = ROOT / "aircraft" / "README.md"
README_START = "## Figures (measured by docs/fidelity.py --readme)"


def climb_at(altitude_m: float, airspeed_mps: float = 22.0) -> float:
    """Full-throttle excess-power climb rate, m/s, at an altitude (true airspeed)."""
    ship = Ownship((0.0, 0.0, -altitude_m), 0.0, airspeed_mps)
    drag = ship.get("fcs/motor-thrust-n")
    ship.set("ap/engage", 0.0)
    ship.set("fcs/throttle-cmd-norm", 1.0)
    ship.run(ship.dt_s)
    return (ship.get("fcs/motor-thrust-n") - drag) * airspeed_mps / (book.MASS_KG * book.G)


def service_ceiling(airspeed_mps: float = 22.0, rate_mps: float = 0.5) -> float:
    """The altitude, m, where the full-throttle climb at airspeed_mps falls to rate_mps."""
    lo, hi = ALTITUDE_M, 12000.0
    while hi - lo > 10.0:
        mid = 0.5 * (lo + hi)
        try:
            ok = climb_at(mid, airspeed_mps) > rate_mps
        except Exception:  # no trim there
            ok = False
        lo, hi = (mid, hi) if ok else (lo, mid)
    return 0.5 * (lo + hi)


def readme_figures() -> str:
    """The README's figures section: trims, climb, stall and top speed, measured in JSBSim."""
    rows = []
    for v in (22.0, 25.0):
        ship = Ownship((0.0, 0.0, -ALTITUDE_M), 0.0, v)
        t = ship.trim
        drag = ship.get("fcs/motor-thrust-n")
        shaft = ship.get("fcs/motor-torque-nm") * ship.get("fcs/motor-omega-rad_sec")
        amps = ship.get("fcs/motor-current-a")
        ship.set("ap/engage", 0.0)
        ship.set("fcs/throttle-cmd-norm", 1.0)
        ship.run(ship.dt_s)
        climb = (ship.get("fcs/motor-thrust-n") - drag) * v / (book.MASS_KG * book.G)
        rows.append((t, drag, shaft, amps, climb))
    cl_max = lift_maximum()
    ceiling = service_ceiling()
    lines = [
        README_START,
        "At 200 m, 11 kg; the throttle is the motor's V_in / 44.4 V.",
        "",
        "| | 22 m/s | 25 m/s |",
        "|---|---|---|",
        "| alpha | " + " | ".join(f"{math.degrees(r[0].alpha_rad):.2f} deg" for r in rows) + " |",
        "| throttle | " + " | ".join(f"{r[0].throttle_norm:.3f}" for r in rows) + " |",
        "| elevator | "
        + " | ".join(f"{math.degrees(r[0].elevator_rad):.2f} deg" for r in rows)
        + " |",
        "| thrust (= drag) | " + " | ".join(f"{r[1]:.2f} N" for r in rows) + " |",
        "| shaft power, battery current | "
        + " | ".join(f"{r[2]:.0f} W, {r[3]:.1f} A" for r in rows)
        + " |",
        "| full-throttle climb (excess power) | "
        + " | ".join(f"{r[4]:.2f} m/s" for r in rows)
        + " |",
        "| electrical power (V_in i), minutes per 100 Wh | "
        + " | ".join(
            f"{watts:.0f} W, {6000.0 / watts:.0f} min"
            for watts in (44.4 * r[0].throttle_norm * r[3] for r in rows)
        )
        + " |",
        "",
        f"Service ceiling (full-throttle climb 0.5 m/s at 22 m/s true airspeed, standard "
        f"atmosphere): {ceiling:.0f} m, where 22 m/s true is "
        f"{22.0 * math.sqrt(book.density(ceiling) / book.RHO_SL):.1f} m/s equivalent (the "
        "motor holds its voltage; no battery sag is modelled).",
        "",
        f"C_L,max {cl_max:.3f} (JSBSim's lift table, elevator 0; the book's blend peaks at "
        f"{book.lift_coefficient_max()[0]:.3f}): 1 g stall {book.stall_speed(cl_max):.2f} m/s at "
        f"sea level, {book.stall_speed(cl_max, book.density(ALTITUDE_M)):.2f} m/s at 200 m. "
        f"Maximum level speed {max_level_speed():.1f} m/s (flown, full throttle). The Ownship's "
        "divergence floors: airspeed 12 m/s, alpha 0.42 rad.",
        "",
    ]
    return "\n".join(lines)


def write_readme() -> None:
    text = README.read_text()
    head, _, rest = text.partition(README_START)
    tail = rest[rest.find("\n## ") :] if "\n## " in rest else ""
    README.write_text(head + readme_figures() + tail.lstrip("\n"))


def ratio(a: float, b: float) -> str:
    return f"{a / b:.2f}"


def ratio_range(a: float, b: tuple[float, float]) -> str:
    """a against a range b: the ratio to its top, then to its bottom."""
    return f"{a / b[1]:.2f}-{a / b[0]:.2f}"


def figures_table() -> str:
    # the book's model as the authors' parameter file has it now; App. E's printed C_D_p 0 in
    # parentheses where it matters (the climb and the top speed)
    own = book.Book().with_cd_p(CD_P_CURRENT)
    printed = book.Book()
    same = book.Book.wellclear()
    trim22 = Ownship((0.0, 0.0, -ALTITUDE_M), 0.0, 22.0).trim
    b22 = own.trim(22.0, altitude_m=ALTITUDE_M)
    rate, beta = turn_rate(25.0, math.radians(30.0))
    b_turn = own.trim(25.0, roll_rad=math.radians(30.0), altitude_m=ALTITUDE_M)
    b_turn_beta = same.trim(
        25.0, roll_rad=math.radians(30.0), altitude_m=ALTITUDE_M, sideslip_rad=beta
    )
    climb, drag, full, shaft = excess_power_climb()
    b_climb = own.climb_rate(22.0, ALTITUDE_M)
    b_climb_printed = printed.climb_rate(22.0, ALTITUDE_M)
    step = altitude_step()
    step_turb = altitude_step("moderate")
    vmax, b_vmax = max_level_speed(), own.max_level_speed(ALTITUDE_M)
    b_vmax_printed = printed.max_level_speed(ALTITUDE_M)
    cl_max = lift_maximum()
    b_cl, b_alpha = book.lift_coefficient_max()
    stall, b_stall = book.stall_speed(cl_max), book.stall_speed(b_cl)
    rdot = aileron_rdot()
    b_rdot = own.aileron_yaw_acceleration(22.0, math.radians(5.0), ALTITUDE_M)
    beta90 = course_step_sideslip()
    beta90_cnp = course_step_sideslip(with_change(CN_P, CN_P.replace("-0.069", "0.069")))
    beta90_ixz = course_step_sideslip(with_change(OLD_IXZ, OLD_IXZ.replace("-", "")))
    ib = ISSUE_BEFORE
    d = math.degrees
    lines = [
        "| quantity | wellclear before (issue) | wellclear now | book's model | ratio now |",
        "|---|---|---|---|---|",
        f"| level trim 22 m/s: alpha, elevator | {ib['alpha22']} deg, {ib['elevator22']} deg | "
        f"{d(trim22.alpha_rad):.2f} deg, {d(trim22.elevator_rad):.2f} deg | "
        f"{d(b22.alpha_rad):.2f} deg, {d(b22.elevator_rad):.2f} deg | "
        f"{ratio(trim22.alpha_rad, b22.alpha_rad)}, "
        f"{ratio(trim22.elevator_rad, b22.elevator_rad)} |",
        f"| 30 deg bank turn at 25 m/s: turn rate | {ib['turn']} deg/s | {d(rate):.2f} deg/s "
        f"(sideslip {d(beta):.2f} deg) | {d(b_turn.turn_rate_rps):.2f} deg/s coordinated, "
        f"{d(b_turn_beta.turn_rate_rps):.2f} at the sideslip flown | "
        f"{ratio(rate, b_turn.turn_rate_rps)}, {ratio(rate, b_turn_beta.turn_rate_rps)} |",
        f"| full-throttle climb at 22 m/s | {ib['climb']} m/s | {climb:.2f} m/s | "
        f"{b_climb:.2f} m/s ({b_climb_printed:.2f} with App. E's superseded C_D_p 0) | "
        f"{ratio(climb, b_climb)} ({ratio(climb, b_climb_printed)}) |",
        f"| +50 m altitude step: 10-90 % rise (time to 90 %) | {ib['rise']} s | "
        f"{step['rise']:.2f} s ({step['t90']:.2f} s) | "
        f"{BOOK_STEP_RISE_S[0]}-{BOOK_STEP_RISE_S[1]} s ({BOOK_STEP_T90_S[0]}-{BOOK_STEP_T90_S[1]}"
        " s): the ch. 6 design with the 7 m/s climb limit, flown independently (issue 26's) | "
        f"{ratio_range(step['rise'], BOOK_STEP_RISE_S)} "
        f"({ratio_range(step['t90'], BOOK_STEP_T90_S)}) |",
        f"| peak climb rate in that step | {ib['peak']} m/s | {step['peak']:.2f} m/s | "
        f"{BOOK_STEP_PEAK_MPS} m/s (issue 14's) | {ratio(step['peak'], BOOK_STEP_PEAK_MPS)} |",
        f"| maximum level speed | {ib['vmax']} m/s | {vmax:.1f} m/s | {b_vmax:.1f} m/s "
        f"({b_vmax_printed:.1f} with App. E's superseded C_D_p 0) | {ratio(vmax, b_vmax)} "
        f"({ratio(vmax, b_vmax_printed)}) |",
        f"| 1 g stall (sea level) | {ib['stall']} m/s | {stall:.2f} m/s (C_L,max {cl_max:.3f}) | "
        f"{b_stall:.2f} m/s (C_L,max {b_cl:.3f} at {b_alpha:.3f} rad) | {ratio(stall, b_stall)} |",
        f"| +5 deg aileron: r-dot | {ib['rdot']} rad/s^2 | {rdot:+.3f} rad/s^2 | "
        f"{b_rdot:+.3f} rad/s^2 | {ratio(rdot, b_rdot)} |",
        f"| sideslip peak in a 90 deg course step | {ib['beta90']} deg | {beta90:.2f} deg | "
        f"{BOOK_BETA90_DEG} deg (issue 14's) | {ratio(beta90, BOOK_BETA90_DEG)} |",
    ]
    b_full = book.propeller(1.0, 22.0, book.density(ALTITUDE_M))[0]
    b_drag = own.trim(22.0, altitude_m=ALTITUDE_M).thrust_n
    b_excess = (b_full - b_drag) * 22.0 / (book.MASS_KG * book.G)
    notes = [
        "",
        f"The +50 m step in moderate turbulence (seed 0): 90 % at {step_turb['t90']:.2f} s, "
        f"overshoot {step_turb['overshoot']:.1f} %, peak climb {step_turb['peak']:.2f} m/s; "
        f"calm: overshoot {step['overshoot']:.1f} %, airspeed {step['vmin']:.2f}.."
        f"{step['vmax']:.2f} m/s (command 22).",
        "",
        f"The climb: the motor is the book's (V_in = 44.4 V x throttle); at 22 m/s level the "
        f"propeller's thrust is {drag:.2f} N (the drag), at full throttle {full:.2f} N, so the "
        f"excess power gives {climb:.2f} m/s. The book's model with the authors' current "
        f"C_D_p {CD_P_CURRENT} climbs {b_climb:.2f} m/s (a steady climb trim; the "
        f"excess-power figure of the same model is {b_excess:.2f}); with App. E's printed "
        f"C_D_p = 0 (an L/D of ~65, the parameter file before its 2025 correction) it would "
        f"climb {b_climb_printed:.2f} m/s. "
        f"Shaft power at 22 m/s cruise: {shaft:.0f} W.",
        "",
        f"The sideslip in a 90 deg course step is C_n_p's, not the cross inertia's: the same "
        f"flight with the book's C_n_p +0.069 peaks at {beta90_cnp:.2f} deg, with the old "
        f"+0.1204 ixz at {beta90_ixz:.2f} deg (copies of the model, flown here). The model "
        "keeps its C_n_p -0.069 (see Differences).",
    ]
    return "\n".join(lines + notes)


def git_csv(rev: str, name: str) -> pd.DataFrame:
    text = subprocess.run(
        ["git", "show", f"{rev}:tests/data/expected_rows/{name}"],
        cwd=ROOT,
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return pd.read_csv(io.StringIO(text))


def summary(df: pd.DataFrame) -> pd.DataFrame:
    g = df.groupby("equipage")
    return pd.DataFrame(
        {
            "rows": g.size(),
            "not ok": g["status"].apply(lambda s: int((s != "ok").sum())),
            "NMAC": g["nmac"].apply(lambda s: int(s.astype(str).eq("True").sum())),
            "LoWC": g["lowc"].apply(lambda s: int(s.astype(str).eq("True").sum())),
            "extra path m (mean)": g["extra_path_m"].mean(),
            "min horizontal m (median)": g["min_horizontal_m"].median(),
            "vertical at min m (median)": g["vertical_at_min_m"].apply(lambda s: s.abs().median()),
        }
    )


def rows_comparison(before_rev: str) -> str:
    out = []
    for name in ROWS:
        old = summary(git_csv(before_rev, name))
        new = summary(pd.read_csv(ROOT / "tests" / "data" / "expected_rows" / name))
        out.append(f"\n### {name}\n")
        out.append(
            "| equipage | NMAC before -> after | LoWC before -> after | not ok | "
            "extra path m, mean | min horizontal m, median | vertical at min m, median |"
        )
        out.append("|---|---|---|---|---|---|---|")
        for eq in new.index:
            o, n = old.loc[eq], new.loc[eq]
            out.append(
                f"| {eq} | {int(o['NMAC'])} -> {int(n['NMAC'])} | {int(o['LoWC'])} -> "
                f"{int(n['LoWC'])} | {int(o['not ok'])} -> {int(n['not ok'])} | "
                f"{o['extra path m (mean)']:.1f} -> {n['extra path m (mean)']:.1f} | "
                f"{o['min horizontal m (median)']:.1f} -> {n['min horizontal m (median)']:.1f} | "
                f"{o['vertical at min m (median)']:.1f} -> {n['vertical at min m (median)']:.1f} |"
            )
    return "\n".join(out)


# README.md's five-equipage table of the main job, measured on the old model (b922ec8)
# README.md's five-equipage table of the main job, measured on the old model (b922ec8):
# NMACs, LoWC (its ratio x 300 unequipped losses), paired extra path median, m
MAIN_JOB_BEFORE = {
    "none": (87, 300, 0.0),
    "local-level": (0, 299, 4.5),
    "local-level-wc": (0, 83, 219.0),
    "mvp": (1, 45, 244.0),
    "bands": (0, 26, 36.0),
}


def main_job(run_dir: Path) -> str:
    """The main job's five equipages (wellclear batch --n 300 --seed 1 --equipage ...)."""
    rows = pd.read_csv(run_dir / "encounters.csv")
    new = summary(rows)
    path = rows.pivot(index="encounter_id", columns="equipage", values="path_length_m")
    out = [
        "\n## The main job, before and after\n",
        "`wellclear batch --n 300 --seed 1 --equipage none,local-level,local-level-wc,mvp,bands`;"
        " before: README.md's table (the old model; LoWC counts from its ratios x 300),",
        "after: this model.\n",
        "| equipage | NMAC before -> after | LoWC before -> after | paired extra path m, median "
        "before -> after | not ok | min horizontal m, median | vertical at min m, median |",
        "|---|---|---|---|---|---|---|",
    ]
    for eq in new.index:
        n = new.loc[eq]
        nmac, lowc, extra = MAIN_JOB_BEFORE.get(eq, (-1, -1, math.nan))
        paired = float((path[eq] - path["none"]).median())
        out.append(
            f"| {eq} | {nmac} -> {int(n['NMAC'])} | ~{lowc} -> {int(n['LoWC'])} | "
            f"{extra:.1f} -> {paired:.1f} | {int(n['not ok'])} | "
            f"{n['min horizontal m (median)']:.1f} | {n['vertical at min m (median)']:.1f} |"
        )
    return "\n".join(out)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", default=BEFORE_REV, help="git revision of the old rows")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "fidelity.md")
    parser.add_argument("--main-job", type=Path, help="a run directory of the main job")
    parser.add_argument(
        "--readme", action="store_true", help="also rewrite aircraft/README.md's figures section"
    )
    args = parser.parse_args()
    if args.readme:
        write_readme()
        print(f"wrote {README}")
    text = "\n".join(
        [
            "# Fidelity: the JSBSim Aerosonde against Beard & McLain's model",
            "",
            "Written by `python docs/fidelity.py` (every figure measured in JSBSim, or computed",
            "by tests/aircraft/oracles/book.py, the book's model rebuilt).",
            "tests/aircraft/test_book_figures.py and tests/aircraft/test_vertical_channel.py pin",
            "the same figures.",
            "",
            figures_table(),
            "",
            EXPLANATIONS,
            "",
            "## The stored batch rows, before and after (tests/data/expected_rows)",
            "",
            f"Before: git revision {args.before} (the old model); after: the rows stored now.",
            rows_comparison(args.before),
            main_job(args.main_job) if args.main_job else "",
            "",
        ]
    )
    args.out.write_text(text)
    print(f"wrote {args.out}")
    return 0


EXPLANATIONS = """## What changed and why

- **Cross inertia sign.** JSBSim builds its inertia matrix with +ixz off the diagonal
  (FGMassBalance: J(1,3) = ixz, its `GetIxz()` returns -J(1,3)), i.e. its `<ixz>` is minus
  the book's Jxz = integral of x z dm. The model had +0.1204, the book's -0.1204; it now has
  -0.1204, and a +5 deg aileron yaws the airframe the book's way (test_book_figures).
- **The motor** is the book's (supplement ch. 4: KV 145 rpm/V, 0.042 ohm, 1.5 A no-load,
  44.4 V, the 20 in propeller's C_T(J), C_Q(J)) in the FCS's Throttle channel, its thrust and
  torque applied as external forces; the throttle is V_in / V_max. JSBSim's electric engine
  (constant power x throttle, 1100 W) is gone.
- **C_D_p 0.043 is the book's value now.** The authors' parameter file was corrected from
  App. E's printed C_D_p = 0 (an L/D of ~65) to 0.043 in 2025, so the table's "book's model"
  is that file; against the printed 0 the climb and top-speed ratios would be the ones in
  parentheses (more throttle in trim with 0.043: 0.70 against 0.60 at 22 m/s).
- **Differences from the authors' files:** C_n_p -0.069, the sign of their MATLAB and
  Simulink files; their Python file has +0.069. We follow the negative
  sign: a roll rate yaws a wing against the roll (adverse yaw), and the usual wing estimate
  C_n_p ~ -C_L/8 gives -0.08 at the 22 m/s trim's C_L of 0.67; the stored rows are flown with
  it; the course step's sideslip above is its doing. And the elevator's drag C_D_de |de| (the
  book: C_D_de de, which a negative trim elevator makes a thrust). With these applied
  (oracles.book.Book.wellclear()) the trims agree within 0.5 %.
- **The vertical channel** is the same successive loop, retuned: altitude gain 0.25 -> 0.7 /s,
  climb limit 3 -> 7 m/s (the airframe's sustained full-throttle climb), descent limit 4 m/s
  (faster descents gain airspeed in updrafts: 5 m/s added 1.3 m/s in moderate turbulence),
  pitch command limit 0.35 -> 0.45 rad (a 7 m/s climb at 22 m/s needs ~0.40 rad), climb-rate
  PI 0.03/0.01 -> 0.08/0.04, speed PI 0.2/0.03 -> 0.08/0.015 and climb feed-forward 0.15 ->
  0.05 for the motor's ~2.7 times larger thrust per throttle. The path manager's altitude
  lead is 1 / k_h = 1.43 s. The resolvers (mvp, bands) plan with the aircraft's own limit,
  the smaller of its climb and descent limits (4 m/s; harness.flight.config.resolver_limits).
"""


if __name__ == "__main__":
    sys.exit(main())
