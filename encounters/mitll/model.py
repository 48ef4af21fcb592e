"""Encounters from an MIT LL encounter model: the ownship's mission paired with intruders that
fly tracks sampled from the model.

One encounter (MitllSettings, encounters/models/mitll.toml, names the figures):

1. The ownship and the air as the random encounter model draws them (encounters.scene): an
   altitude from ownship.altitude_ft (default 100-400 ft AGL, where small UAS fly), a course
   uniform in 0-360 deg, a straight or dog-leg mission, calm air. The number of intruders
   from geometry.n_intruders_p; each intruder's time of closest approach t_cpa uniform in
   geometry.t_cpa_s; the duration the last t_cpa + geometry.duration_after_cpa_s.
2. Each intruder's track from the parameter file: the initial network conditioned on the
   fixed variables and the altitude layer (intruder.altitude_layer, the L bin: its dynamics
   are those the data saw at that height), then the 1 Hz Markov chain, with the model's
   1st-99th percentile limits; flown as a tabulated intruder (encounters.types.StateTable,
   the track update integrated exactly between the 1 Hz rows).
3. Where it meets the ownship. Encounters between two aircraft moving independently happen
   at a rate proportional to their relative speed, so the pair is tilted by it, exactly, by
   rejection: the track is kept with probability gbar(v_i, v_o) / (v_o + v_max), gbar the mean
   relative speed over a uniform relative heading (mean_relative_speed: the complete elliptic
   integral of the second kind E(m) with the parameter m = k^2 = 4 v_i v_o / (v_i + v_o)^2,
   which scipy.special.ellipe takes; the published pairing tool passes k, ~2 % low at 150 and
   100 ft/s), then the heading drawn uniform and kept with probability |v_rel| / (v_i + v_o).
   Speeds and headings are those at t_cpa (v_o the ownship's nominal ground velocity).
4. The miss. Horizontal miss hmd uniform in [0, geometry.hmd_max_ft] on a side left or right
   of the relative velocity (50/50), so that the relative position is perpendicular to the
   relative velocity at t_cpa (a closest pass); vertical miss vmd (intruder above > 0)
   uniform over [a, geometry.vmd_max_ft], a = max(-vmd_max, the lowest vmd that keeps the
   intruder's whole track at or above intruder.min_altitude_ft). The track is kept with
   probability (vmd_max - a) / (2 vmd_max): as if vmd were uniform in [-vmd_max, vmd_max] and
   the draws under the ground refused, but without looking at the vmd that is drawn.
5. A start inside the minimum initial separation is refused: when, for the worst miss the
   proposal could draw, the horizontal separation at t = 0 is under
   intruder.min_initial_horizontal_ft and the vertical one under
   intruder.min_initial_vertical_ft (each its own value: the published tool gives the
   vertical minimum the horizontal one's), or the start is inside the NMAC volume.

So every refusal depends on the track, the heading and the ownship alone, never on the miss:
the proposal replaces only the miss's distribution, and the weight p / q of each intruder is
exact. Proposal (proposal.*): a defensive mixture; with probability f = core_fraction the miss
is drawn uniform in the core [0, core_hmd] x ([-core_vmd, core_vmd] within [a, vmd_max]), else
from the target p; w = p / ((1 - f) p + f q_core) (at most 1 / (1 - f)). An encounter's weight
is its intruders' product; E[w] = 1 under the proposal.

The geometry written (Geometry: t_cpa_s, hmd_m, vmd_m, approach_angle_deg) is the nominal
closest pass of the flown table against the nominal mission (encounters.motion.closest_pass),
which is the sampled one unless a turning track passes closer at another time.
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import numpy.typing as npt
from scipy import special  # type: ignore[import-untyped]

from aircraft.data import AircraftData
from encounters.errors import InputError
from encounters.geometry import nominal_pass
from encounters.mitll.files import DATA_DIR
from encounters.mitll.sampler import BayesNetModel, load
from encounters.mitll.settings import (
    MitllSettings,
    check_settings,
    load_settings,
    resolve_parameter_file,
    settings_from_dict,
)
from encounters.mitll.units import (
    ACCELERATION,
    ALTITUDE,
    FT_M,
    SPEED,
    TURN_RATE,
    UNITS,
    VERTICAL_RATE,
)
from encounters.model_config import RandomModelConfig, check_config
from encounters.motion import (
    TrackArrays,
    closest_pass,
    integrate_rates,
    tabulated_states,
    track_arrays,
)
from encounters.scene import Scene, draw_scene, random_sign, uniform_in
from encounters.types import (
    NMAC_VOLUME,
    Encounter,
    Geometry,
    IntruderSpec,
    JsonObject,
    StateTable,
)
from encounters.validation import check_envelope, validate

FloatArray = npt.NDArray[np.float64]

TRACKS_PER_DRAW = 8  # tracks sampled at once (vectorised) while an encounter needs them
MAX_TRACKS_PER_INTRUDER = 2000
MAX_HEADING_DRAWS = 10_000
ALTITUDE_CHECK_STEP_S = 0.1  # the altitude floor is checked on this grid along the track
DYNAMICS = (SPEED, ACCELERATION, VERTICAL_RATE, TURN_RATE)


def mean_relative_speed(v1: float, v2: float) -> float:
    """Mean of |v1 e^{i a} - v2 e^{i b}| over a uniform relative heading b - a:
    (2 / pi) (v1 + v2) E(m), m = 4 v1 v2 / (v1 + v2)^2, E the complete elliptic integral of
    the second kind in the parameter m = k^2 (scipy.special.ellipe's argument)."""
    total = v1 + v2
    if total <= 0.0:
        return 0.0
    m = 4.0 * v1 * v2 / (total * total)
    return float(2.0 / math.pi * total * special.ellipe(m))


@functools.lru_cache(maxsize=8)
def _bayes_net(path: str, pseudo_initial: float, pseudo_transition: float) -> BayesNetModel:
    """A parameter file's model, read once per process (sampling does not change it)."""
    return load(
        path, pseudo_count_initial=pseudo_initial, pseudo_count_transition=pseudo_transition
    )


@dataclass(frozen=True)
class Draw:
    """What one intruder was sampled with: the miss at t_cpa against the nominal mission (side
    +1 left of the relative velocity), the initial heading, the lowest vmd the floor allowed,
    the weight p / q and whether the miss came from the proposal's core."""

    t_cpa_s: float
    hmd_m: float
    vmd_m: float
    side: float
    heading_rad: float
    vmd_low_m: float
    weight: float
    core: bool

    def __str__(self) -> str:
        return (
            f"t_cpa {self.t_cpa_s:.2f} s, hmd {self.hmd_m:.1f} m, vmd {self.vmd_m:.1f} m "
            f"sampled{' (proposal core)' if self.core else ''}, weight {self.weight:.6g}"
        )


class _Tracks:
    """An encounter's supply of sampled tracks (SI rates), drawn TRACKS_PER_DRAW at a time."""

    def __init__(self, model: MitllEncounterModel, rng: np.random.Generator, steps: int) -> None:
        self._model, self._rng, self._steps = model, rng, steps
        self._queue: Iterator[tuple[float, FloatArray, FloatArray, FloatArray]] = iter(())

    def next(self) -> tuple[float, FloatArray, FloatArray, FloatArray]:
        """(speed at t = 0, turn rates (steps), accelerations (steps), vertical rates
        (steps + 1)), m/s, rad/s, m/s^2, m/s."""
        for track in self._queue:
            return track
        self._queue = self._draw()
        return next(self._queue)

    def _draw(self) -> Iterator[tuple[float, FloatArray, FloatArray, FloatArray]]:
        m = self._model
        tracks = m.bayes_net.sample_tracks(
            TRACKS_PER_DRAW, self._steps, self._rng, fixed=m.fixed_bins
        )
        si = {label: np.asarray(tracks.values[label]) * UNITS[label].to_si for label in DYNAMICS}
        n = self._steps
        for j in range(len(tracks)):
            yield (
                float(si[SPEED][j, 0]),
                si[TURN_RATE][j, :n],
                si[ACCELERATION][j, :n],
                si[VERTICAL_RATE][j, : n + 1],
            )


class MitllEncounterModel:
    """Samples encounters from an MIT LL encounter model (the module docstring)."""

    def __init__(
        self,
        settings: MitllSettings | None = None,
        *,
        base_dir: str | os.PathLike[str] | None = None,
        source: str = "<mitll settings>",
        expect_sha256: str | None = None,
    ) -> None:
        self.settings = s = settings if settings is not None else MitllSettings()
        self.source = source
        self.base_dir = None if base_dir is None else str(base_dir)
        check_settings(s, source)
        self.parameter_path = resolve_parameter_file(
            s, None if base_dir is None else Path(base_dir), source
        )
        self.bayes_net = _bayes_net(
            str(self.parameter_path), s.pseudo_count_initial, s.pseudo_count_transition
        )
        if expect_sha256 is not None and self.bayes_net.sha256 != expect_sha256:
            raise InputError(
                str(self.parameter_path),
                "sha256",
                f"{self.bayes_net.sha256} is not the {expect_sha256} asked for",
            )
        labels = self.bayes_net.labels
        missing = [v for v in DYNAMICS if v not in labels]
        if missing:
            raise InputError(
                source,
                "parameter_file",
                f"{self.parameter_file} has no "
                + ", ".join(missing)
                + " (a model of conventional aircraft needs "
                + ", ".join(DYNAMICS)
                + ")",
            )
        fixed = dict(s.fixed)
        if s.altitude_layer is not None:
            if ALTITUDE not in labels or self.bayes_net.categorical[labels.index(ALTITUDE)]:
                raise InputError(
                    source,
                    "intruder.altitude_layer",
                    f"{self.parameter_file} has no altitude variable L",
                )
            fixed[ALTITUDE] = s.altitude_layer
        r = self.bayes_net.params.initial.r
        for label, b in fixed.items():
            key = (
                "intruder.altitude_layer"
                if label == ALTITUDE and s.altitude_layer
                else (f"fixed.{label}")
            )
            if label not in labels:
                raise InputError(
                    source,
                    key,
                    f"no variable {label!r} in {self.parameter_file}"
                    " (its variables: " + ", ".join(labels) + ")",
                )
            if not 1 <= b <= r[labels.index(label)]:
                raise InputError(
                    source, key, f"{b} is not a bin of {label} (1 to {r[labels.index(label)]})"
                )
        self.fixed_bins = fixed
        self.scene_config = RandomModelConfig(
            name=s.name,
            t_cpa_s=s.t_cpa_s,
            duration_after_cpa_s=s.duration_after_cpa_s,
            ownship_airspeed_mps=s.ownship_airspeed_mps,
            ownship_altitude_m=(s.ownship_altitude_ft[0] * FT_M, s.ownship_altitude_ft[1] * FT_M),
            p_dogleg=s.p_dogleg,
        )
        check_config(self.scene_config, source)
        limits = self.bayes_net.limits.speed_kt
        edges = self.bayes_net.params.boundaries[labels.index(SPEED)]
        top_kt = limits[1] if limits is not None else float(edges[-1]) if edges is not None else 0
        # Between rows the interpolated speed may pass the rows' by a hair: a margin, so that
        # the acceptance probability of step 3 stays a probability.
        self.speed_bound_mps = 1.1 * top_kt * UNITS[SPEED].to_si
        try:  # fixed bins of probability 0 are bad settings, not a bad parameter file
            self.bayes_net.sample_initial(1, np.random.default_rng(0), self.fixed_bins)
        except InputError as exc:
            raise InputError(source, "fixed", exc.problem) from None

    # -- what the model is ---------------------------------------------------------------

    @property
    def name(self) -> str:
        return self.settings.name

    @property
    def parameter_file(self) -> str:
        return self.parameter_path.name

    @property
    def parameter_sha256(self) -> str:
        return self.bayes_net.sha256

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> MitllEncounterModel:
        return cls(load_settings(path), base_dir=Path(path).resolve().parent, source=str(path))

    def check_aircraft(self, aircraft: AircraftData, source: str) -> None:
        s = self.settings
        check_envelope(
            aircraft,
            source,
            s.ownship_airspeed_mps,
            "ownship.airspeed_mps",
            s.ownship_altitude_ft[0] * FT_M,
            "ownship.altitude_ft",
        )

    def layer_band_ft(self) -> tuple[float, float] | None:
        """The altitude band (ft AGL) of intruder.altitude_layer in this parameter file (its
        L boundaries: a layer's band is the file's, not a fixed one); None without a layer."""
        layer = self.settings.altitude_layer
        if layer is None:
            return None
        edges = self.bayes_net.params.boundaries[self.bayes_net.labels.index(ALTITUDE)]
        assert edges is not None  # L is numeric (checked on construction)
        return float(edges[layer - 1]), float(edges[layer])

    def layer_mismatch(self) -> str | None:
        """Why the layer's band does not cover the ownship's altitudes (both bands named), or
        None when it does: its tracks are then those of aircraft flying at other altitudes."""
        band = self.layer_band_ft()
        own_lo, own_hi = self.settings.ownship_altitude_ft
        if band is None or band[0] <= own_lo and own_hi <= band[1]:
            return None
        return (
            f"layer {self.settings.altitude_layer} of {self.parameter_path.stem} is "
            f"{band[0]:g}-{band[1]:g} ft AGL, which does not cover the ownship's "
            f"{own_lo:g}-{own_hi:g} ft AGL (ownship.altitude_ft): the intruders fly the "
            "tracks of aircraft seen in that layer, moved to the ownship's altitudes"
        )

    @classmethod
    def from_dict(cls, data: JsonObject, path: str | os.PathLike[str]) -> MitllEncounterModel:
        """From a settings file's parsed table (encounters.model_from_name reads it once)."""
        return cls(
            settings_from_dict(data, str(path)),
            base_dir=Path(path).resolve().parent,
            source=str(path),
        )

    def to_dict(self) -> JsonObject:
        return {
            "model": "mitll",
            "name": self.name,
            "description": self.settings.description,
            "parameter_file": self.parameter_file,
            "sha256": self.parameter_sha256,  # the parameter file's
            "encounter": self.encounter_text(),
            "parameter_shipped": self.parameter_path.parent == DATA_DIR,
            "settings": self.settings.to_dict(),
        }

    def encounter_text(self) -> str:
        """What one encounter is, in a sentence (the report's conditions box shows it)."""
        s = self.settings
        n = len(s.n_intruders_p)
        who = "one intruder" if n == 1 else f"1 to {n} intruders"
        layer = f", drawn in its altitude layer {s.altitude_layer}" if s.altitude_layer else ""
        text = (
            f"The ownship on its mission at {s.ownship_altitude_ft[0]:g}-"
            f"{s.ownship_altitude_ft[1]:g} ft AGL and {who} flying a track of "
            f"{self.parameter_file}{layer}, each passing the ownship's nominal mission "
            f"{s.t_cpa_s[0]:g}-{s.t_cpa_s[1]:g} s after the start at a horizontal miss "
            f"uniform in 0-{s.hmd_max_ft:g} ft and a vertical miss uniform in "
            f"+-{s.vmd_max_ft:g} ft above {s.min_altitude_ft:g} ft AGL, speeds and heading "
            "in proportion to the relative speed"
        )
        if s.core_fraction > 0:
            text += (
                f"; importance-sampled: {s.core_fraction:g} of the misses in the core "
                f"[0, {s.core_hmd_ft:g}] ft x +-{s.core_vmd_ft:g} ft, weights undo it"
            )
        return text

    def __repr__(self) -> str:
        return f"MitllEncounterModel(name={self.name!r}, parameter_file={self.parameter_file!r})"

    def __reduce__(
        self,
    ) -> tuple[
        Callable[[MitllSettings, str | None, str, str], MitllEncounterModel],
        tuple[MitllSettings, str | None, str, str],
    ]:
        # Workers read the parameter file themselves (once per process) rather than receive
        # its tables; the sha256 makes sure it is the same file.
        return (_rebuild, (self.settings, self.base_dir, self.source, self.parameter_sha256))

    # -- sampling ------------------------------------------------------------------------

    def sample(self, rng: np.random.Generator, *, encounter_id: str | None = None) -> Encounter:
        return self.sample_with_draws(rng, encounter_id=encounter_id)[0]

    def sample_with_draws(
        self, rng: np.random.Generator, *, encounter_id: str | None = None
    ) -> tuple[Encounter, tuple[Draw, ...]]:
        """An encounter and what was drawn for each intruder (the same as sample's)."""
        s = self.settings
        tag = int(rng.integers(0, 2**48))
        n = int(rng.choice(len(s.n_intruders_p), p=s.n_intruders_p)) + 1
        t_cpas = [uniform_in(rng, s.t_cpa_s) for _ in range(n)]
        duration = max(t_cpas) + s.duration_after_cpa_s
        scene = draw_scene(rng, self.scene_config, t_cpas[0], duration)
        tracks = _Tracks(self, rng, math.ceil(duration - 1e-9))
        intruders, draws = [], []
        for k, t_cpa in enumerate(t_cpas):
            spec, draw = self._intruder(rng, tracks, scene, duration, t_cpa, f"intruder-{k + 1}")
            intruders.append(spec)
            draws.append(draw)
        enc = Encounter(
            id=encounter_id if encounter_id is not None else f"mitll-{tag:012x}",
            duration_s=duration,
            ownship=scene.ownship,
            intruders=tuple(intruders),
            environment=scene.environment,
            geometry=intruders[0].geometry,
            weight=math.prod(d.weight for d in draws),
            description=f"sampled from the MIT LL encounter model {s.name!r} "
            f"({self.parameter_file}); "
            + "; ".join(f"intruder-{k + 1}: {d}" for k, d in enumerate(draws)),
        )
        enc = replace(enc, expect_nmac=any(nominal_pass(enc, i).nmac for i in range(n)))
        validate(enc, f"<model {s.name}>")
        return enc, tuple(draws)

    def _intruder(
        self,
        rng: np.random.Generator,
        tracks: _Tracks,
        scene: Scene,
        duration: float,
        t_cpa: float,
        ident: str,
    ) -> tuple[IntruderSpec, Draw]:
        s = self.settings
        wind = scene.environment.wind_ned
        own_p, own_v = scene.ownship.nominal_states_at([0.0, t_cpa], wind)
        vo = own_v[1, :2]
        so = float(np.hypot(*vo))
        own_alt = -float(own_p[1, 2])
        own_climb_to_cpa = float(own_p[0, 2] - own_p[1, 2])  # altitude gained from 0 to t_cpa
        hmd_max, vmd_max = s.hmd_max_ft * FT_M, s.vmd_max_ft * FT_M
        grid = np.append(np.arange(0.0, duration, ALTITUDE_CHECK_STEP_S), [duration, t_cpa])
        for _ in range(MAX_TRACKS_PER_INTRUDER):
            v0, turn, acc, climb = tracks.next()
            base = integrate_rates((0.0, 0.0, 0.0), 0.0, v0, turn, acc, climb)
            p_c, v_c = tabulated_states(base, [t_cpa])
            si = float(np.hypot(v_c[0, 0], v_c[0, 1]))
            # 3. the speed pair at the encounter rate, then the heading
            if not self._keep_speeds(rng, si, so):
                continue
            psi0, v_rel = self._heading(rng, v_c[0, :2], vo, si + so)
            # 4. the room for the vertical miss above the floor
            pos, _ = tabulated_states(base, grid)
            dz_min = float(np.min(p_c[0, 2] - pos[:, 2]))  # lowest altitude minus that at CPA
            floor = s.min_altitude_ft * FT_M
            low = max(-vmd_max, floor - own_alt - dz_min)
            if low >= vmd_max or rng.random() * 2.0 * vmd_max >= vmd_max - low:
                continue
            # 5. the start, for the worst miss the proposal could draw
            rot = complex(math.cos(psi0), math.sin(psi0))
            moved = rot * complex(p_c[0, 0], p_c[0, 1])  # the intruder's path 0 -> t_cpa
            own_moved = complex(own_p[1, 0] - own_p[0, 0], own_p[1, 1] - own_p[0, 1])
            d = moved - own_moved
            u = v_rel / abs(v_rel)
            along = abs((d * u.conjugate()).real)
            across = abs((d * u.conjugate()).imag)
            h_start = math.hypot(along, max(0.0, across - hmd_max))
            # vertical separation at t = 0: vmd + c (each one's altitude gained to t_cpa)
            c = own_climb_to_cpa - float(-p_c[0, 2])
            v_start = 0.0 if low <= -c <= vmd_max else min(abs(low + c), abs(vmd_max + c))
            if (
                h_start < s.min_initial_horizontal_ft * FT_M
                and v_start < s.min_initial_vertical_ft * FT_M
            ) or NMAC_VOLUME.contains(h_start, v_start):
                continue
            hmd, vmd, weight, core = self._miss(rng, low)
            side = random_sign(rng)
            normal = u * 1j  # left of the relative velocity
            cpa = complex(own_p[1, 0], own_p[1, 1]) + side * hmd * normal
            target = (cpa.real, cpa.imag, -(own_alt + vmd))
            spec = self._placed(ident, base, rot, moved, p_c[0, 2], target)
            found = closest_pass(
                scene.ownship,
                spec,
                wind,
                duration,
                (NMAC_VOLUME.horizontal_m, NMAC_VOLUME.vertical_m),
            )
            geometry = Geometry(found.t_cpa_s, found.hmd_m, found.vmd_m, found.approach_angle_deg)
            draw = Draw(t_cpa, hmd, vmd, side, psi0, low, weight, core)
            return replace(spec, geometry=geometry), draw
        raise InputError(
            self.source,
            "intruder",
            f"no valid intruder in "
            f"{MAX_TRACKS_PER_INTRUDER} tracks; loosen intruder.min_altitude_ft or "
            "the minimum initial separation",
        )

    def _keep_speeds(self, rng: np.random.Generator, si: float, so: float) -> bool:
        """Keep the pair with probability gbar(si, so) / (so + the intruders' speed bound)."""
        bound = so + self.speed_bound_mps
        g = mean_relative_speed(si, so)
        if g > bound:
            raise RuntimeError(f"intruder speed {si} m/s above the bound {bound - so} m/s")
        return bool(rng.random() * bound < g)

    def _heading(
        self, rng: np.random.Generator, v_c: FloatArray, vo: FloatArray, bound: float
    ) -> tuple[float, complex]:
        """Initial heading, uniform and kept with probability |v_rel| / bound; and v_rel (at
        t_cpa, north + i east)."""
        vc, own = complex(v_c[0], v_c[1]), complex(vo[0], vo[1])
        for _ in range(MAX_HEADING_DRAWS):
            psi0 = float(rng.uniform(0.0, 2.0 * math.pi))
            v_rel = complex(math.cos(psi0), math.sin(psi0)) * vc - own
            if rng.random() * bound < abs(v_rel):
                return psi0, v_rel
        raise RuntimeError("no heading accepted")  # probability (1 - 2/pi)^10000

    def _miss(self, rng: np.random.Generator, low: float) -> tuple[float, float, float, bool]:
        """(hmd, vmd, weight p / q, drawn in the core) with vmd's target uniform in
        [low, vmd_max]."""
        s = self.settings
        hmd_max, vmd_max = s.hmd_max_ft * FT_M, s.vmd_max_ft * FT_M
        core_h, core_v = s.core_hmd_ft * FT_M, s.core_vmd_ft * FT_M
        f = s.core_fraction
        core_lo = max(-core_v, low)
        has_core = f > 0.0 and core_lo < core_v
        core = has_core and rng.random() < f
        if core:
            hmd, vmd = float(rng.uniform(0.0, core_h)), float(rng.uniform(core_lo, core_v))
        else:
            hmd, vmd = float(rng.uniform(0.0, hmd_max)), float(rng.uniform(low, vmd_max))
        if not has_core:
            return hmd, vmd, 1.0, False
        p = 1.0 / (hmd_max * (vmd_max - low))
        inside = hmd <= core_h and core_lo <= vmd <= core_v
        q_core = 1.0 / (core_h * (core_v - core_lo)) if inside else 0.0
        return hmd, vmd, p / ((1.0 - f) * p + f * q_core), core

    def _placed(
        self,
        ident: str,
        base: TrackArrays,
        rot: complex,
        moved: complex,
        down_cpa: float,
        target: tuple[float, float, float],
    ) -> IntruderSpec:
        """The track turned by the heading and moved so that it passes target at t_cpa."""
        times, pos, vel = base
        z = rot * (pos[:, 0] + 1j * pos[:, 1])
        vz = rot * (vel[:, 0] + 1j * vel[:, 1])
        shift = complex(target[0], target[1]) - moved
        arrays = track_arrays(
            times,
            np.column_stack(
                [z.real + shift.real, z.imag + shift.imag, pos[:, 2] + (target[2] - down_cpa)]
            ),
            np.column_stack([vz.real, vz.imag, vel[:, 2]]),
        )
        table = StateTable.from_arrays(arrays)
        return IntruderSpec.tabulated(ident, self.settings.intruder_class, table)


def _rebuild(
    settings: MitllSettings, base_dir: str | None, source: str, sha256: str
) -> MitllEncounterModel:
    return MitllEncounterModel(settings, base_dir=base_dir, source=source, expect_sha256=sha256)
