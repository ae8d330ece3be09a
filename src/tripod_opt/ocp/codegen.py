"""CasADi functions compiled to C and loaded back, cached on disk by the hash of their code.

CasADi evaluates an SX function in its virtual machine, about 5 ns per instruction. The lifted route
(`lifted.py`) evaluates a few small SX functions at every constraint point and every IPOPT iteration — the
stance legs' closed-form IK, its Jacobian and its curvature, some 5,000 instructions per point — and that
was a fifth of a solve. Compiled with the system's C compiler they run about 6× faster.

`compiled(functions)` writes the functions' C code with CasADi's code generator, compiles it once into a
shared library under the cache directory (named by the SHA-256 of the code, the compiler and its flags),
and returns the library's functions (`casadi.external`), which behave like the originals. The functions
depend on the robot and the posture only (never on footholds, timing or grid), so one library per robot
serves every run and study point on a machine. Without a working compiler, or with `TRIPOD_OPT_CODEGEN=0`,
it returns the functions themselves: the same numbers, in CasADi's virtual machine.

The cache directory is `$TRIPOD_OPT_CACHE`, else `$XDG_CACHE_HOME/tripod_opt`, else `~/.cache/tripod_opt`.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as ca

FLAGS = ("-O1", "-fPIC", "-shared")  # -O1: most of -O2's speed for these straight-line functions, half its time
COMPILE_TIMEOUT_S = 300


def cache_dir() -> Path:
    root = os.environ.get("TRIPOD_OPT_CACHE")
    if root:
        return Path(root)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "tripod_opt"


def enabled() -> bool:
    return os.environ.get("TRIPOD_OPT_CODEGEN", "1") != "0" and _compiler() is not None


def _compiler() -> str | None:
    return shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")


def _version(compiler: str) -> str:
    try:
        return subprocess.run([compiler, "--version"], capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        return ""


def _source(functions: list[ca.Function], directory: Path) -> Path:
    generator = ca.CodeGenerator("tripod_codegen.c", {"with_header": False})
    for fn in functions:
        generator.add(fn)
    generator.generate(str(directory) + os.sep)
    return directory / "tripod_codegen.c"


def compiled(functions: list[ca.Function]) -> list[ca.Function]:
    """`functions` (unique names) from a compiled and cached library, or themselves where none can be built."""
    if not functions or not enabled():
        return functions
    compiler = _compiler()
    with tempfile.TemporaryDirectory() as tmp:
        source = _source(functions, Path(tmp))
        code = source.read_bytes()
        key = hashlib.sha256(code + " ".join(FLAGS).encode() + _version(compiler).encode()).hexdigest()[:24]
        library = cache_dir() / f"{key}.so"
        if not library.is_file():
            try:
                _build(compiler, source, library)
            except (OSError, subprocess.SubprocessError) as error:
                warnings.warn(f"codegen: compiling with {compiler} failed ({error}); CasADi's virtual machine "
                              "evaluates the functions instead", RuntimeWarning, stacklevel=2)
                return functions
    return [ca.external(fn.name(), str(library)) for fn in functions]


def _build(compiler: str, source: Path, library: Path) -> None:
    """Compile to a temporary name beside `library`, then move it into place: other processes (a study's
    workers) see either no library or a whole one."""
    library.parent.mkdir(parents=True, exist_ok=True)
    partial = library.with_name(f".{library.stem}.{os.getpid()}.tmp.so")
    try:
        subprocess.run([compiler, *FLAGS, str(source), "-o", str(partial), "-lm"], check=True,
                       capture_output=True, timeout=COMPILE_TIMEOUT_S)
        os.replace(partial, library)
    finally:
        partial.unlink(missing_ok=True)
