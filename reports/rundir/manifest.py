"""manifest.json: what made a run directory (`Manifest`), read with every error naming its
field; the first format (written before schema_version) is read too (`_from_format_1`)."""

from __future__ import annotations

import dataclasses
import json
import shlex
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from reports.rundir.errors import ForeignRunDir, ManifestError, NotARunDir
from reports.rundir.files import MANIFEST, Location, Where

SCHEMA_VERSION = 2
KINDS = ("batch", "run", "sweep")  # the commands that write a run directory


class _Fields:
    """Typed access to one JSON object of manifest.json; errors name the dotted field."""

    def __init__(self, path: str, value: Any, where: str) -> None:
        if not isinstance(value, dict):
            raise ManifestError(path, where or "manifest", "is not an object")
        self.path, self.value, self.where = path, value, where

    def _name(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def get(self, key: str, kind: type | tuple[type, ...], default: Any = ...) -> Any:
        if key not in self.value:
            if default is ...:
                raise ManifestError(self.path, self._name(key), "missing")
            return default
        value = self.value[key]
        bad_int = kind is int and isinstance(value, bool)
        if not isinstance(value, kind) or bad_int:
            names = kind.__name__ if isinstance(kind, type) else "/".join(k.__name__ for k in kind)
            raise ManifestError(self.path, self._name(key), f"expected {names}, got {value!r}")
        return value

    def sub(self, key: str) -> _Fields:
        return _Fields(self.path, self.get(key, dict), self._name(key))

    def strings(self, key: str, default: Any = ...) -> tuple[str, ...]:
        items = self.get(key, list, default)
        if not all(isinstance(s, str) for s in items):
            raise ManifestError(self.path, self._name(key), "expected a list of strings")
        return tuple(items)

    def refuse_unknown(self, known: Iterable[str]) -> None:
        extra = sorted(set(self.value) - set(known))
        if extra:
            raise ManifestError(self.path, self._name(extra[0]), "unknown field")


@dataclass(frozen=True)
class Source:
    """Where a spec's encounters come from: a model, or files flown in turn."""

    kind: str  # "model" or "files"
    model: dict[str, Any] | None = None  # the model's to_dict()
    files: tuple[str, ...] = ()  # absolute paths
    sha256: tuple[str, ...] = ()  # of each file
    encounters: tuple[dict[str, Any], ...] = ()  # each file's encounter (encounter_to_dict)

    def to_dict(self) -> dict[str, Any]:
        if self.kind == "model":
            return {"kind": "model", "model": self.model}
        out: dict[str, Any] = {
            "kind": "files",
            "files": list(self.files),
            "sha256": list(self.sha256),
        }
        if self.encounters:
            out["encounters"] = list(self.encounters)
        return out

    @classmethod
    def _from(cls, f: _Fields) -> Source:
        kind = f.get("kind", str)
        if kind == "model":
            f.refuse_unknown(("kind", "model"))
            return cls("model", model=f.get("model", dict))
        if kind != "files":
            raise ManifestError(f.path, f._name("kind"), f"expected model or files, got {kind!r}")
        f.refuse_unknown(("kind", "files", "sha256", "encounters"))
        encounters = f.get("encounters", list, [])
        if not all(isinstance(e, dict) for e in encounters):
            raise ManifestError(f.path, f._name("encounters"), "expected a list of objects")
        return cls(
            "files",
            files=f.strings("files"),
            sha256=f.strings("sha256"),
            encounters=tuple(encounters),
        )


@dataclass(frozen=True)
class Spec:
    """What was flown: encounters [first, first + n) of the source, each once per equipage,
    with the loop config; seed is the batch seed (a `run`'s run seed); seeding says how the
    seeds of encounter i derive from it. A resumed batch must ask for the same spec."""

    seed: int
    n: int
    first: int
    equipages: tuple[str, ...]
    source: Source
    loop: dict[str, Any]
    seeding: str

    def to_dict(self) -> dict[str, Any]:
        return {
            "seed": self.seed,
            "n": self.n,
            "first": self.first,
            "equipages": list(self.equipages),
            "source": self.source.to_dict(),
            "loop": self.loop,
            "seeding": self.seeding,
        }

    @classmethod
    def _from(cls, f: _Fields) -> Spec:
        f.refuse_unknown(("seed", "n", "first", "equipages", "source", "loop", "seeding"))
        return cls(
            seed=f.get("seed", int),
            n=f.get("n", int),
            first=f.get("first", int),
            equipages=f.strings("equipages"),
            source=Source._from(f.sub("source")),
            loop=f.get("loop", dict),
            seeding=f.get("seeding", str),
        )

    def file_of(self, index: int) -> str | None:
        """The file encounter `index` comes from (files flown in turn), or None for a model."""
        files = self.source.files
        return files[index % len(files)] if files else None


@dataclass(frozen=True)
class Resume:
    """A later command that continued the directory."""

    command: str
    time: str


@dataclass(frozen=True)
class Manifest:
    """manifest.json: what made a run directory.

    kind: the command that wrote it ("batch" or "run"); command: its command line; time: when
    it started (UTC, ISO 8601); spec: what was flown; versions: the packages the rows depend on;
    resumes: the commands that continued it.

    rerun and rerun_file are command-line templates (argv, str.format fields, literal braces
    doubled) that the writing command fills in from its spec: rerun flies encounter {index}
    alone with the same rows; rerun_file flies the file of encounter {index} ({file}) with the
    run seed {seed}; export writes encounter {encounter} flown under {equipage} from the run
    directory {run_dir} as a {format} file ({stem}: a file name of the two). Empty when there is
    none (export: a manifest written before it had one).

    config: what the report says of the loop config, as the writer named it (the report reads
    no flight code): "kind" ("defaults", "shipped" or "own"), "name" (a shipped config's, else
    ""), "defaults" (the loop's default config when written, as spec.loop holds a config).
    Empty in a manifest written before it had one.

    volumes: the volume each equipped equipage protected, as the writer computed it with the
    flight's own function (planner.volumes): {equipage: {"volume": "planning" | "protected",
    "radius_m", "half_height_m"}}, a local-level planner's with "fallbacks" too: the volumes
    ([{"radius_m", "half_height_m"}], in turn) it plans again with when a plan does not clear
    its own. Empty in a manifest written before it had one (the report then computes them from
    spec.loop with the same functions).
    """

    kind: str
    command: str
    time: str
    spec: Spec
    versions: dict[str, str | None]
    rerun: tuple[str, ...] = ()
    rerun_file: tuple[str, ...] = ()
    export: tuple[str, ...] = ()
    resumes: tuple[Resume, ...] = ()
    config: dict[str, Any] = field(default_factory=dict)
    volumes: dict[str, Any] = field(default_factory=dict)
    schema_version: int = SCHEMA_VERSION

    def to_dict(self) -> dict[str, Any]:
        return {
            "schema_version": self.schema_version,
            "kind": self.kind,
            "command": self.command,
            "time": self.time,
            "spec": self.spec.to_dict(),
            "versions": dict(self.versions),
            "rerun": list(self.rerun),
            "rerun_file": list(self.rerun_file),
            "export": list(self.export),
            "resumes": [dataclasses.asdict(r) for r in self.resumes],
            **({"config": dict(self.config)} if self.config else {}),
            **({"volumes": dict(self.volumes)} if self.volumes else {}),
        }

    @classmethod
    def from_dict(cls, value: Any, path: str = MANIFEST) -> Manifest:
        """The manifest of a JSON object; ManifestError naming the field when it is not one.
        Reads the first format too (written before schema_version, by `batch` and `run`)."""
        f = _Fields(path, value, "")
        if "schema_version" not in f.value and f.value.get("format") == 1:
            return _from_format_1(f)
        version = f.get("schema_version", int)
        if version != SCHEMA_VERSION:
            raise ManifestError(
                path,
                "schema_version",
                f"{version} is not {SCHEMA_VERSION}: written by another version of wellclear",
            )
        f.refuse_unknown(d.name for d in dataclasses.fields(cls))
        kind = f.get("kind", str)
        if kind not in KINDS:
            raise ManifestError(path, "kind", f"expected one of {KINDS}, got {kind!r}")
        versions = f.get("versions", dict)
        if not all(isinstance(v, str | None) for v in versions.values()):
            raise ManifestError(path, "versions", "expected strings or null")
        resumes = []
        for i, item in enumerate(f.get("resumes", list, [])):
            r = _Fields(path, item, f"resumes[{i}]")
            r.refuse_unknown(("command", "time"))
            resumes.append(Resume(r.get("command", str), r.get("time", str)))
        manifest = cls(
            kind=kind,
            command=f.get("command", str),
            time=f.get("time", str),
            spec=Spec._from(f.sub("spec")),
            versions=versions,
            rerun=f.strings("rerun", []),
            rerun_file=f.strings("rerun_file", []),
            export=f.strings("export", []),
            resumes=tuple(resumes),
            config=_config(f),
            volumes=_volumes(f),
        )
        for name in ("rerun", "rerun_file", "export"):
            try:
                fields = _EXPORT_FIELDS if name == "export" else {}
                manifest._fill(getattr(manifest, name), 0, 0, **fields)
            except (KeyError, IndexError, ValueError) as exc:
                raise ManifestError(path, name, f"not a command template: {exc}") from None
        return manifest

    def resumed(self, command: str, at: str) -> Manifest:
        return dataclasses.replace(self, resumes=(*self.resumes, Resume(command, at)))

    def _fill(self, template: Sequence[str], index: int, seed: int, **fields: str) -> str:
        if not template:
            return ""
        file = self.spec.file_of(index) or ""
        return shlex.join(t.format(index=index, file=file, seed=seed, **fields) for t in template)

    def rerun_command(self, index: int) -> str:
        """The command that flies encounter `index` alone, its rows identical; "" if none."""
        return self._fill(self.rerun, index, 0)

    def rerun_file_command(self, index: int, seed: int) -> str:
        """The command that flies encounter `index`'s file with run seed `seed`; "" if none."""
        if self.spec.file_of(index) is None:
            return ""
        return self._fill(self.rerun_file, index, seed)

    def export_command(
        self, run_dir: str, index: int, encounter_id: str, equipage: str, fmt: str
    ) -> str:
        """The command that writes encounter `index` (`encounter_id`) flown under `equipage`
        from `run_dir` as a `fmt` file; "" if the manifest has no export template."""
        safe = "".join(
            c if c.isalnum() or c in "-_." else "-" for c in f"{encounter_id}-{equipage}"
        )
        stem = safe.strip("-.") or "encounter"  # no option-like or hidden file name
        if run_dir.startswith("-"):
            run_dir = f"./{run_dir}"
        return self._fill(
            self.export,
            index,
            0,
            run_dir=run_dir,
            encounter=encounter_id,
            equipage=equipage,
            format=fmt,
            stem=stem,
        )


CONFIG_KINDS = ("defaults", "shipped", "own")


def _config(f: _Fields) -> dict[str, Any]:
    """manifest.json's "config" ({} when it has none)."""
    if "config" not in f.value:
        return {}
    c = f.sub("config")
    c.refuse_unknown(("kind", "name", "defaults"))
    kind = c.get("kind", str)
    if kind not in CONFIG_KINDS:
        raise ManifestError(c.path, "config.kind", f"expected one of {CONFIG_KINDS}, got {kind!r}")
    name = c.get("name", str)
    if (kind == "shipped") != bool(name):
        raise ManifestError(c.path, "config.name", "a shipped config's name, and only its")
    return {"kind": kind, "name": name, "defaults": c.get("defaults", dict)}


VOLUME_KINDS = ("planning", "protected")


def _volumes(f: _Fields) -> dict[str, Any]:
    """manifest.json's "volumes" ({} when it has none)."""
    if "volumes" not in f.value:
        return {}
    out: dict[str, Any] = {}
    for equipage, entry in f.get("volumes", dict).items():
        v = _Fields(f.path, entry, f"volumes.{equipage}")
        v.refuse_unknown(("volume", "radius_m", "half_height_m", "fallbacks"))
        kind = v.get("volume", str)
        if kind not in VOLUME_KINDS:
            raise ManifestError(
                f.path,
                f"volumes.{equipage}.volume",
                f"expected one of {', '.join(VOLUME_KINDS)}, got {kind!r}",
            )
        sizes = {k: float(v.get(k, (int, float))) for k in ("radius_m", "half_height_m")}
        out[str(equipage)] = {"volume": kind, **sizes}
        if "fallbacks" in v.value:
            out[str(equipage)]["fallbacks"] = [
                _cylinder(_Fields(f.path, item, f"volumes.{equipage}.fallbacks[{i}]"))
                for i, item in enumerate(v.get("fallbacks", list))
            ]
    return out


def _cylinder(f: _Fields) -> dict[str, float]:
    f.refuse_unknown(("radius_m", "half_height_m"))
    return {k: float(f.get(k, (int, float))) for k in ("radius_m", "half_height_m")}


_EXPORT_FIELDS = {
    "run_dir": "run",
    "encounter": "e",
    "equipage": "none",
    "format": "daa",
    "stem": "e-none",
}


def _from_format_1(f: _Fields) -> Manifest:
    """A manifest of the first format: a batch's (with "spec") or a run's."""
    common = {
        "command": f.get("command", str),
        "time": f.get("time", str),
        "versions": f.get("versions", dict),
    }
    resumes = tuple(
        Resume(str(r.get("command")), str(r.get("time")))
        for r in f.get("resumes", list, [])
        if isinstance(r, dict)
    )
    if "spec" in f.value:
        return Manifest(kind="batch", spec=Spec._from(f.sub("spec")), resumes=resumes, **common)
    source = Source(
        "files",
        files=(f.get("encounter_file", str),),
        sha256=(f.get("encounter_sha256", str),),
        encounters=(f.get("encounter", dict),),
    )
    spec = Spec(
        seed=f.get("seed", int),
        n=1,
        first=0,
        equipages=f.strings("equipages"),
        source=source,
        loop=f.get("loop", dict),
        seeding="run seed: the seed given",
    )
    return Manifest(kind="run", spec=spec, **common)


def utc_now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def read_manifest(run_dir: Where) -> Manifest:
    """The directory's manifest; NotARunDir when it has none, ManifestError when it is bad."""
    loc = Location.of(run_dir)
    if loc.remote:
        try:
            text = loc.read(MANIFEST).decode("utf-8", errors="replace")
        except FileNotFoundError:
            raise NotARunDir(loc.url, MANIFEST, "not a run directory (no manifest.json)") from None
        shown = loc.child(MANIFEST)
    else:
        root = loc.local()
        if not root.is_dir():
            raise NotARunDir(root, "run directory", "does not exist or is not a directory")
        path = root / MANIFEST
        if not path.is_file():
            raise NotARunDir(root, MANIFEST, "not a run directory (no manifest.json)")
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ManifestError(path, "json", f"unreadable: {exc}") from None
        shown = str(path)
    try:
        value = json.loads(text)
    except ValueError as exc:
        raise ManifestError(shown, "json", f"unreadable: {exc}") from None
    return Manifest.from_dict(value, shown)


def has_manifest(run_dir: Where) -> bool:
    loc = Location.of(run_dir)
    return loc.exists(MANIFEST) if loc.remote else (loc.local() / MANIFEST).exists()


def written_by(run_dir: Where) -> str | None:
    """The kind of command that wrote the directory, None when it holds no manifest."""
    if not has_manifest(run_dir):
        return None
    return read_manifest(run_dir).kind


def refuse_foreign(run_dir: Where, kind: str) -> None:
    """ForeignRunDir unless the directory is new to a `kind` command or written by one."""
    writer = written_by(run_dir)
    if writer is not None and writer != kind:
        raise ForeignRunDir(Location.of(run_dir).child(MANIFEST), writer, kind)
