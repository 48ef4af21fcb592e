"""The random encounter model: sample the geometry at CPA, then fly the intruder back from it.

Distributions (RandomModelConfig; every (lo, hi) is uniform; defaults in brackets):

* ownship: airspeed [22 m/s], altitude [200-400 m], course uniform 0-360 deg, start at
  (0, 0, -altitude); mission a straight line or, with p_dogleg [0.5], a dog-leg turning
  left/right by dogleg_turn_deg [20-90 deg] at a time at least dogleg_clear_of_cpa_s [15 s]
  before or after the first intruder's CPA (so that CPA lies on a leg), each leg >= 10 s
  and long enough to turn; the nominal mission ends mission_ends_before_s [10 s] before
  duration_s.
* environment: wind speed [0 m/s] in a uniform direction, turbulence levels by probability
  [calm]. With wind the geometry holds against the nominal ground track at ground speed.
* number of intruders: P(1), P(2), ... = n_intruders_p [0.8, 0.15, 0.05].
* per intruder: t_cpa_s [30-60 s]; hmd_m [0-400 m]; vmd_m [-45-45 m]; approach angle
  [-180-180 deg] (intruder course minus ownship course at CPA); the side of the miss left or
  right 50/50; class by probability [small UAS 0.7, general aviation 0.3] with a speed range
  [15-45 m/s, 45-75 m/s] (speed at t = 0); level with p_level [0.5], else climbing or
  descending 50/50 at |rate| from the class's range [0.5-2.5 m/s, 0.5-3 m/s]; with p_maneuver
  [0.3] one maneuver starting at t_cpa + maneuver_start_from_cpa_s [-20-5 s] (at t >= 0), a
  turn [p 0.5: 1.5-6 deg/s left/right through 30-120 deg], a climb/descent [p 0.3: 1-3 m/s by
  20-80 m up/down] or a speed change [p 0.2: 0.5-2 m/s^2 to a speed from the class's range].
* duration_s = the largest t_cpa + duration_after_cpa_s [40 s].

An intruder that would start within min_start_range_m [300 m] of the ownship or fly below
min_intruder_altitude_m [15 m] is redrawn (t_cpa kept), so the distributions above are those
conditioned on validity (about 1 per cent of draws with the defaults, mostly slow
overtakes). With defaults the unequipped P(NMAC) on the nominal paths is about 0.3 and every
other encounter is a near miss inside the well-clear volume.

Importance sampling (importance_core_fraction > 0): that share of intruders draws (hmd, vmd)
uniformly from the core box [0, core_hmd] x [-core_vmd, core_vmd]; each intruder's weight is
p(hmd, vmd) / ((1 - f) p + f q), and an encounter's weight the product.
"""

from __future__ import annotations

import math
import os
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from aircraft.data import AircraftData
from encounters.errors import InputError
from encounters.geometry import nominal_pass
from encounters.model_config import RandomModelConfig, check_config, config_from_dict, load_config
from encounters.motion import segment_table, wrap_rad
from encounters.scene import Scene, draw_scene, random_sign, uniform_in
from encounters.tomlfile import read_toml
from encounters.types import (
    Encounter,
    Geometry,
    IntruderSpec,
    JsonObject,
    Maneuver,
    OwnshipSpec,
    Vec3,
)
from encounters.validation import check_envelope, validate

MAX_REDRAWS = 200
MODELS_DIR = Path(__file__).resolve().parent / "models"


@runtime_checkable
class EncounterModel(Protocol):
    """Something that draws encounters from a generator."""

    @property
    def name(self) -> str: ...

    def sample(self, rng: np.random.Generator, *, encounter_id: str | None = None) -> Encounter:
        """One encounter; the same generator state gives the same encounter."""
        ...

    def to_dict(self) -> JsonObject:
        """What the model is, for a run's manifest (JSON-ready)."""
        ...

    def check_aircraft(self, aircraft: AircraftData, source: str) -> None:
        """Refuse (InputError: source, the model's key) an aircraft whose envelope the model's
        ownship would leave: its airspeed, or its lowest altitude."""
        ...


_u = uniform_in
_sign = random_sign
_Scene = Scene


class RandomEncounterModel:
    """Samples CPA geometry and builds the intruder from it (the module docstring)."""

    def __init__(self, config: RandomModelConfig | None = None) -> None:
        self.config = config if config is not None else RandomModelConfig()
        check_config(self.config, f"<model {self.config.name}>")

    @property
    def name(self) -> str:
        return self.config.name

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> RandomEncounterModel:
        return cls(load_config(path))

    def to_dict(self) -> JsonObject:
        return {"model": "random", "name": self.name, "config": self.config.to_dict()}

    def __repr__(self) -> str:
        return f"RandomEncounterModel(name={self.name!r})"

    def check_aircraft(self, aircraft: AircraftData, source: str) -> None:
        cfg = self.config
        check_envelope(
            aircraft,
            source,
            cfg.ownship_airspeed_mps,
            "ownship_airspeed_mps",
            cfg.ownship_altitude_m[0],
            "ownship_altitude_m",
        )

    def sample(self, rng: np.random.Generator, *, encounter_id: str | None = None) -> Encounter:
        cfg = self.config
        tag = int(rng.integers(0, 2**48))
        n = int(rng.choice(len(cfg.n_intruders_p), p=cfg.n_intruders_p)) + 1
        t_cpas = [_u(rng, cfg.t_cpa_s) for _ in range(n)]
        duration = max(t_cpas) + cfg.duration_after_cpa_s
        scene = self._scene(rng, t_cpas[0], duration)
        intruders, weight = [], 1.0
        for k, t_cpa in enumerate(t_cpas):
            intr, w = self._intruder(rng, scene, duration, t_cpa, f"intruder-{k + 1}")
            intruders.append(intr)
            weight *= w
        enc = Encounter(
            id=encounter_id if encounter_id is not None else f"rnd-{tag:012x}",
            duration_s=duration,
            ownship=scene.ownship,
            intruders=tuple(intruders),
            environment=scene.environment,
            geometry=intruders[0].geometry,
            weight=weight,
            description=f"sampled from the random encounter model {cfg.name!r}",
        )
        nmac = any(nominal_pass(enc, i).nmac for i in range(n))
        enc = replace(enc, expect_nmac=nmac)
        validate(enc, f"<model {cfg.name}>")
        return enc

    def _scene(self, rng: np.random.Generator, t_cpa: float, duration: float) -> _Scene:
        return draw_scene(rng, self.config, t_cpa, duration)

    def _miss(self, rng: np.random.Generator) -> tuple[float, float, float]:
        """(hmd, vmd, weight)."""
        cfg = self.config
        f = cfg.importance_core_fraction
        if f > 0 and rng.random() < f:
            hmd = float(rng.uniform(0.0, cfg.importance_core_hmd_m))
            vmd = float(rng.uniform(-cfg.importance_core_vmd_m, cfg.importance_core_vmd_m))
        else:
            hmd, vmd = _u(rng, cfg.hmd_m), _u(rng, cfg.vmd_m)
        if f == 0:
            return hmd, vmd, 1.0
        p = 1.0 / ((cfg.hmd_m[1] - cfg.hmd_m[0]) * (cfg.vmd_m[1] - cfg.vmd_m[0]))
        in_core = hmd <= cfg.importance_core_hmd_m and abs(vmd) <= cfg.importance_core_vmd_m
        q = 1.0 / (cfg.importance_core_hmd_m * 2 * cfg.importance_core_vmd_m) if in_core else 0.0
        return hmd, vmd, p / ((1 - f) * p + f * q)

    def _intruder(
        self, rng: np.random.Generator, scene: _Scene, duration: float, t_cpa: float, ident: str
    ) -> tuple[IntruderSpec, float]:
        for _ in range(MAX_REDRAWS):
            spec, w = self._draw_intruder(rng, scene, t_cpa, ident)
            if self._usable(spec, scene.ownship, duration):
                return spec, w
        raise InputError(
            f"<model {self.config.name}>",
            "min_start_range_m",
            f"no valid intruder in {MAX_REDRAWS} draws; loosen the validity limits",
        )

    def _usable(self, spec: IntruderSpec, own: OwnshipSpec, duration: float) -> bool:
        cfg = self.config
        dn = spec.position_ned[0] - own.position_ned[0]
        de = spec.position_ned[1] - own.position_ned[1]
        if math.hypot(dn, de) < cfg.min_start_range_m:
            return False
        tab = segment_table(spec)
        times = np.concatenate([[0.0, duration], tab.t0_s[tab.t0_s < duration]])
        pos, _ = spec.states_at(times)
        return bool(np.min(-pos[:, 2]) >= cfg.min_intruder_altitude_m)

    def _draw_intruder(
        self, rng: np.random.Generator, scene: _Scene, t_cpa: float, ident: str
    ) -> tuple[IntruderSpec, float]:
        cfg = self.config
        cls = cfg.classes[int(rng.choice(len(cfg.classes), p=[c.probability for c in cfg.classes]))]
        speed = _u(rng, cls.speed_mps)
        level = rng.random() < cfg.p_level
        climb = 0.0 if level else _sign(rng) * _u(rng, cls.vertical_rate_mps)
        alpha_deg = _u(rng, cfg.approach_angle_deg)
        hmd, vmd, weight = self._miss(rng)
        side = _sign(rng)
        kind, t_m = -1, 0.0
        if rng.random() < cfg.p_maneuver:
            kind = int(rng.choice(3, p=cfg.maneuver_kind_p))
            t_m = max(0.0, t_cpa + _u(rng, cfg.maneuver_start_from_cpa_s))
        # The ownship at CPA, on its nominal mission.
        po, vo = scene.ownship.nominal_states_at([t_cpa], scene.environment.wind_ned)
        course_cpa = math.atan2(vo[0, 1], vo[0, 0])
        heading_cpa = course_cpa + math.radians(alpha_deg)
        heading0 = heading_cpa
        maneuver: Maneuver | None = None
        if kind == 0:  # turn: heading0 is what it was before turning into heading_cpa
            rate = _sign(rng) * math.radians(_u(rng, cfg.turn_rate_deg_s))
            sweep = math.radians(_u(rng, cfg.turn_angle_deg))
            turned = min(abs(rate) * max(t_cpa - t_m, 0.0), sweep)
            heading0 = heading_cpa - math.copysign(turned, rate)
            target = wrap_rad(heading0 + math.copysign(sweep, rate))
            maneuver = Maneuver(t_m, turn_rate_rad_s=rate, target_heading_rad=target)
        elif kind == 1:  # climb/descent, relative to the altitude at t_m (start altitude 0)
            vs = _u(rng, cfg.vertical_speed_mps)
            change = _sign(rng) * _u(rng, cfg.altitude_change_m)
            maneuver = Maneuver(t_m, vertical_speed_mps=vs, target_altitude_m=climb * t_m + change)
        elif kind == 2:
            acc = _u(rng, cfg.acceleration_mps2)
            maneuver = Maneuver(t_m, acceleration_mps2=acc, target_speed_mps=_u(rng, cls.speed_mps))
        heading0 = wrap_rad(heading0)
        maneuvers = (maneuver,) if maneuver is not None else ()
        # Fly from a provisional start at the origin; motion is translation invariant once the
        # altitude target moves with the start.
        trial = IntruderSpec(ident, cls.name, (0.0, 0.0, 0.0), heading0, speed, climb, maneuvers)
        p1, v1 = trial.states_at([t_cpa])
        rel_v = (v1[0, 0] - vo[0, 0], v1[0, 1] - vo[0, 1])
        norm = math.hypot(*rel_v)
        if norm > 1e-9:
            perp = (-rel_v[1] / norm, rel_v[0] / norm)
        else:
            perp = (-math.sin(course_cpa), math.cos(course_cpa))
        cpa_n = po[0, 0] + side * hmd * perp[0]
        cpa_e = po[0, 1] + side * hmd * perp[1]
        cpa_d = po[0, 2] - vmd
        start: Vec3 = (cpa_n - p1[0, 0], cpa_e - p1[0, 1], cpa_d - p1[0, 2])
        if maneuver is not None and maneuver.target_altitude_m is not None:
            maneuver = replace(maneuver, target_altitude_m=maneuver.target_altitude_m - start[2])
            maneuvers = (maneuver,)
        geometry = Geometry(t_cpa, hmd, vmd, alpha_deg)
        spec = IntruderSpec(
            ident, cls.name, start, heading0, speed, climb, maneuvers, geometry=geometry
        )
        return spec, weight


MODEL_KINDS = ("random", "mitll")

if TYPE_CHECKING:  # mypy checks that each kind's model is an EncounterModel
    from encounters.mitll.model import MitllEncounterModel

    _MODELS: tuple[type[EncounterModel], ...] = (RandomEncounterModel, MitllEncounterModel)


def model_from_name(name_or_toml: str | os.PathLike[str]) -> EncounterModel:
    """A model by name ("default", or a file's name under encounters/models/: "mitll") or a
    settings TOML file; the file's `kind` selects the model: "random" (RandomEncounterModel,
    the default when absent) or "mitll" (encounters.mitll.model.MitllEncounterModel)."""
    text = str(name_or_toml)
    if text == "default":
        return RandomEncounterModel()
    path = Path(model_source(text))
    if not path.is_file():
        known = ", ".join(sorted(p.stem for p in MODELS_DIR.glob("*.toml")))
        raise InputError(text, "<model>", f"no such model name or file (names: {known})")
    return model_from_toml(path)


def model_source(name_or_toml: str | os.PathLike[str]) -> str:
    """Where a model named so is read from: a shipped settings file, the file given, or
    "<model default>" (built in); what its errors name."""
    text = str(name_or_toml)
    if text == "default":
        return "<model default>"
    if not Path(text).suffix and (MODELS_DIR / f"{text}.toml").is_file():
        return str(MODELS_DIR / f"{text}.toml")
    return text


def model_from_toml(path: str | os.PathLike[str]) -> EncounterModel:
    """The model a settings TOML file describes (its `kind`, "random" when absent)."""
    data = read_toml(path)
    kind = data.get("kind", "random")
    if kind == "random":
        return RandomEncounterModel(
            config_from_dict({k: v for k, v in data.items() if k != "kind"}, str(path))
        )
    if kind == "mitll":
        from encounters.mitll.model import MitllEncounterModel

        return MitllEncounterModel.from_dict(data, path)
    raise InputError(
        str(path), "kind", f"unknown model kind {kind!r} (known: " + ", ".join(MODEL_KINDS) + ")"
    )


def shipped_models() -> list[tuple[str, str, str]]:
    """(name, kind, description) of each model shipped under encounters/models/ (a random
    model's file has no description key: its own words)."""
    out = []
    for path in sorted(MODELS_DIR.glob("*.toml")):
        data = read_toml(path)
        kind = str(data.get("kind", "random"))
        text = data.get("description")
        if not isinstance(text, str) or not text:
            text = (
                (
                    f"random encounter model: uniform distributions of the geometry at CPA "
                    f"({path.name} documents them)"
                )
                if kind == "random"
                else ""
            )
        out.append((path.stem, kind, text))
    return out


def sample_seed_sequence(seed: int, index: int) -> np.random.SeedSequence:
    """Encounter index of a batch seeded seed: SeedSequence(seed).spawn(...)[index]."""
    return np.random.SeedSequence(seed, spawn_key=(index,))


def sample(seed: int, index: int, model: EncounterModel | str = "default") -> Encounter:
    """Encounter index of a batch seeded seed, id "rnd-<seed>-<index>": the same alone or in a
    batch, in any order, on any machine."""
    m: EncounterModel = model_from_name(model) if isinstance(model, str) else model
    rng = np.random.default_rng(sample_seed_sequence(seed, index))
    return m.sample(rng, encounter_id=f"rnd-{seed}-{index}")


def sample_file(seed: int, index: int, model: EncounterModel | str = "default") -> tuple[str, str]:
    """Encounter index of seed as an encounter file: its name, "rnd-<seed>-<index>.toml", and
    its text (validated; a header says where it comes from)."""
    m: EncounterModel = model_from_name(model) if isinstance(model, str) else model
    from encounters.tomlfile import dumps
    from encounters.validation import validate

    enc = sample(seed, index, m)
    name = f"{enc.id}.toml"
    validate(enc, name)
    header = (
        f"wellclear encounter {enc.id}: encounter {index} of seed {seed}, model {m.name!r}\n"
        "NED metres (down = -altitude), headings clockwise from north, turn > 0 right.\n"
        "geometry: the nominal CPA (t_cpa_s, hmd_m, vmd_m, approach_angle_deg) against the\n"
        "ownship flying its mission; expect_nmac: whether that nominal pass is an NMAC."
    )
    return name, dumps(enc, header=header)


def write_samples(
    out_dir: str | os.PathLike[str],
    n: int,
    seed: int,
    model: EncounterModel | str = "default",
    first: int = 0,
) -> list[Path]:
    """Write encounters first .. first + n - 1 of seed as OUT/rnd-<seed>-<index>.toml."""
    m: EncounterModel = model_from_name(model) if isinstance(model, str) else model
    from encounters.tomlfile import write_text

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for index in range(first, first + n):
        name, text = sample_file(seed, index, m)
        paths.append(write_text(out / name, text))
    return paths
