"""The DAIDALUS runtime of the `daidalus` equipage: the shipped jar and configurations, the
Java runtime and JPype it needs, and the JVM, started once per process.

The JVM starts on the first call of `jvm` (a JVM does not survive a fork, and the batch's
pool starts its workers by forkserver or spawn: each worker starts its own). Without Java or
JPype, `require_daidalus` raises `DaidalusUnavailable`, one line naming what to install.
`jar_version` reads DAIDALUS's version from the jar without starting a JVM.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import shutil
import struct
import zipfile
from pathlib import Path
from typing import Any

from encounters.errors import InputError
from harness.flight.errors import DaidalusUnavailable

DATA_DIR = Path(__file__).with_name("daidalus_data")
JAR = DATA_DIR / "DAIDALUSv2.0.4.jar"
LICENCE = DATA_DIR / "DAIDALUS2-NOSA.pdf"
CONFIGURATION_DIR = DATA_DIR / "configurations"
CONFIGURATIONS = ("sUAS", "DO_365B_no_SUM")
INSTALL_JAVA = "apt-get install default-jre-headless"
INSTALL_JPYPE = 'pip install "wellclear[daidalus]"'


def configuration_path(configuration: str) -> Path:
    """The file of a configuration: a shipped name, else a path (a bad one: InputError)."""
    if configuration in CONFIGURATIONS:
        return CONFIGURATION_DIR / f"{configuration}.conf"
    if (
        "/" not in configuration
        and os.sep not in configuration
        and not configuration.endswith(".conf")
    ):
        raise InputError(
            "[equipage.daidalus]",
            "configuration",
            f"must be one of {CONFIGURATIONS} or a path to a .conf file, got {configuration!r}",
        )
    path = Path(configuration).expanduser()
    if not path.is_file():
        raise InputError(str(path), "configuration", "no such DAIDALUS configuration file")
    return path


def file_sha256(path: Path) -> str:
    """The sha256 of a file's bytes, hex."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def java_executable() -> Path | None:
    """The `java` the JVM is taken from: $JAVA_HOME/bin/java, else the one on PATH."""
    home = os.environ.get("JAVA_HOME")
    if home:
        java = Path(home) / "bin" / "java"
        if java.is_file():
            return java
    found = shutil.which("java")
    return Path(found) if found else None


def require_daidalus() -> Path:
    """Check (without starting a JVM) that DAIDALUS can run here: JPype importable and a
    `java`; the java found. DaidalusUnavailable, naming what to install, otherwise."""
    if importlib.util.find_spec("jpype") is None:
        raise DaidalusUnavailable(
            "jpype", "JPype (the Python-Java bridge) is not installed", INSTALL_JPYPE
        )
    java = java_executable()
    if java is None:
        raise DaidalusUnavailable(
            "java", "no Java runtime (no `java` on PATH or in JAVA_HOME)", INSTALL_JAVA
        )
    return java


def _jvm_library(java: Path) -> str | None:
    """libjvm of the runtime `java` belongs to (None: leave it to JPype's search)."""
    home = java.resolve().parent.parent
    for rel in (
        "lib/server/libjvm.so",
        "lib/client/libjvm.so",
        "jre/lib/amd64/server/libjvm.so",
        "lib/server/libjvm.dylib",
        "bin/server/jvm.dll",
    ):
        if (home / rel).is_file():
            return str(home / rel)
    return None


_jvm_pid: int | None = None  # the process that started the JVM


def jvm() -> Any:
    """The jpype module with the JVM started (once per process, with the shipped jar)."""
    global _jvm_pid
    java = require_daidalus()
    import jpype  # type: ignore[import-untyped]

    if jpype.isJVMStarted():
        if _jvm_pid is not None and _jvm_pid != os.getpid():
            raise RuntimeError(
                f"DAIDALUS: the JVM was started in process {_jvm_pid}, which then forked this "
                "one; a JVM does not survive a fork: start it in the worker"
            )
        return jpype
    path = _jvm_library(java)
    try:
        jpype.startJVM(
            *([path] if path else []),
            "-Djava.awt.headless=true",
            classpath=[str(JAR)],
            convertStrings=False,
        )
    except Exception as exc:  # JPype raises OSError, RuntimeError or SystemError
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise DaidalusUnavailable(
            "jvm", f"the JVM of {java} did not start ({first})", INSTALL_JAVA
        ) from exc
    _jvm_pid = os.getpid()
    return jpype


def jar_version() -> str:
    """DaidalusParameters.VERSION as the shipped jar compiled it (its constant, read from the
    class file, so the driver of a batch records it without starting a JVM)."""
    with zipfile.ZipFile(JAR) as jar:
        data = jar.read("gov/nasa/larcfm/ACCoRD/DaidalusParameters.class")
    return _constant_string(data, "VERSION")


def _constant_string(data: bytes, field: str) -> str:
    """The ConstantValue of a static final String field of a class file (JVMS 4.4, 4.5)."""
    count = struct.unpack_from(">H", data, 8)[0]
    pool: dict[int, tuple[int, Any]] = {}
    at, i = 10, 1
    sizes = {
        3: 4,
        4: 4,
        5: 8,
        6: 8,
        7: 2,
        8: 2,
        9: 4,
        10: 4,
        11: 4,
        12: 4,
        15: 3,
        16: 2,
        17: 4,
        18: 4,
        19: 2,
        20: 2,
    }
    while i < count:
        tag = data[at]
        if tag == 1:
            n = struct.unpack_from(">H", data, at + 1)[0]
            pool[i] = (1, data[at + 3 : at + 3 + n].decode("utf-8", "replace"))
            at += 3 + n
        else:
            pool[i] = (tag, struct.unpack_from(">H", data, at + 1)[0])
            at += 1 + sizes[tag]
        i += 2 if tag in (5, 6) else 1
    n_interfaces = struct.unpack_from(">H", data, at + 6)[0]
    at += 8 + 2 * n_interfaces
    n_fields = struct.unpack_from(">H", data, at)[0]
    at += 2
    for _ in range(n_fields):
        name_index, _desc, n_attrs = struct.unpack_from(">HHH", data, at + 2)
        at += 8
        for _ in range(n_attrs):
            attr_name, length = struct.unpack_from(">HI", data, at)
            if pool[name_index][1] == field and pool[attr_name][1] == "ConstantValue":
                tag, utf8 = pool[struct.unpack_from(">H", data, at + 6)[0]]
                if tag == 8:
                    return str(pool[utf8][1])
            at += 6 + length
    raise ValueError(f"no String constant {field} in the class file")
