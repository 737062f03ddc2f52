"""Compiler flags in one place, the host shared library, and the cross builds for the ECU."""

from __future__ import annotations

import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from k2gen.controllers import catalogue
from k2gen.errors import K2GenError
from k2gen.native.shipped import shipped_path


def _project_root() -> Path:
    """The checkout k2gen runs from, or the working directory when k2gen is installed."""
    checkout = Path(__file__).resolve().parents[2]
    return checkout if (checkout / "pyproject.toml").is_file() else Path.cwd()


REPO_ROOT = _project_root()
GENERATED_DIR = REPO_ROOT / "generated"
BUILD_DIR = REPO_ROOT / "build"

#: what every build of generated C uses: strict C99, no contraction, no fast-math, so
#: that the double build equals the CasADi reference bit for bit; errno is never read,
#: so sqrt can be the FPU instruction (its result is correctly rounded either way)
COMMON_FLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fno-fast-math", "-fno-math-errno")
WARNING_FLAGS = ("-Wall", "-Wextra", "-Wpedantic", "-Werror")
#: the one build line the integrator is shown everywhere (guide, header comment, README):
#: any C99 compiler with these flags builds a generated folder, self-test included
BUILD_FLAGS = COMMON_FLAGS + WARNING_FLAGS
BUILD_LINE = "cc " + " ".join(BUILD_FLAGS)
SHARED_FLAGS = ("-fPIC", "-shared")
#: what an ECU integrator's build enforces on every generated controller
STRICT_FLAGS = ("-Wall", "-Wextra", "-Wpedantic", "-Wshadow", "-Wconversion", "-Werror")
#: and on the float32 twins: any promotion to double is an error
FLOAT32_FLAGS = ("-Wdouble-promotion",)
#: cross builds also report stack use per function and the call graph (.su, .ci files)
CROSS_FLAGS = ("-ffunction-sections", "-fdata-sections", "-fstack-usage",
               "-fcallgraph-info=su", "-g")


@dataclass(frozen=True)
class CrossTarget:
    """A Cortex-M the controllers are cross-built for, and the QEMU machine that runs it."""

    name: str
    cpu_flags: tuple[str, ...]
    qemu_machine: str
    qemu_cpu: str


#: C real type -> target: float32 twins on a Cortex-M4F, float64 builds on a Cortex-M7 with
#: a double-precision FPU
CROSS_TARGETS = {
    "float": CrossTarget("cortex-m4f", ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard",
                                        "-mfpu=fpv4-sp-d16"), "mps2-an386", "cortex-m4"),
    "double": CrossTarget("cortex-m7", ("-mcpu=cortex-m7", "-mthumb", "-mfloat-abi=hard",
                                        "-mfpu=fpv5-d16"), "mps2-an500", "cortex-m7"),
}
CROSS_CC = "arm-none-eabi-gcc"


def baseline_source() -> Path:
    """The hand-written k2_ampc, the reference a generated step is measured against.

    The bench on x86 and the PIL on the Cortex-M compile it; it computes on the generated
    header's types and state.
    """
    return shipped_path("c_harness/k2_ampc_baseline.c")


#: the architecture a controller without a hand-written twin is set against
REFERENCE_BASELINE = "k2_ampc"


def has_baseline(prefix: str) -> bool:
    """Whether :func:`baseline_source` implements this controller's own law (the catalogue says)."""
    return catalogue.controller(prefix).architecture.hand_written is not None


def baseline_of(prefix: str, real: str) -> str:
    """The controller whose hand-written law ``prefix`` is measured against."""
    if has_baseline(prefix):
        return prefix
    return catalogue.architecture(REFERENCE_BASELINE).prefix(real)


def baseline_defines(prefix: str) -> list[str]:
    """What :func:`baseline_source` is compiled with next to ``<prefix>.h``."""
    defines = [f"-DK2B_PREFIX={prefix}", f"-DK2B_PREFIX_UPPER={prefix.upper()}",
               f'-DK2B_HEADER="{prefix}.h"']
    entry = catalogue.controller(prefix)
    defines += [f"-D{d}" for d in entry.architecture.hand_written or ()]
    return [*defines, "-DK2B_F32"] if entry.real == "float" else defines


def strict_flags(real: str) -> tuple[str, ...]:
    """Warnings the integrator builds a controller of this real type with."""
    return STRICT_FLAGS + (FLOAT32_FLAGS if real == "float" else ())


def require_tool(name: str, debian_package: str) -> str:
    """The path of a tool, or a clear error naming the Debian package that brings it."""
    path = shutil.which(name)
    if path is None:
        raise K2GenError(name, f"installed (Debian package {debian_package}; make tools)", None)
    return path


def cross_compile(prefix: str, real: str, out_dir: Path,
                  generated_dir: Path = GENERATED_DIR) -> Path:
    """Cross-compile ``generated/<prefix>/<prefix>.c`` for its target; the object's path.

    The ``.su`` (stack per function) and ``.ci`` (call graph) files land beside it.
    """
    target = CROSS_TARGETS[real]
    out_dir.mkdir(parents=True, exist_ok=True)
    obj = out_dir / f"{prefix}.o"
    cmd = [require_tool(CROSS_CC, "gcc-arm-none-eabi"), *COMMON_FLAGS, *target.cpu_flags,
           *CROSS_FLAGS, *strict_flags(real), "-c", str(generated_dir / prefix / f"{prefix}.c"),
           "-o", str(obj)]
    subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=out_dir)
    calib_obj = out_dir / f"{prefix}_calib.o"
    cmd[-3:] = [str(calib_source(prefix, generated_dir)), "-o", str(calib_obj)]
    subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=out_dir)
    return obj


def compiler() -> str:
    """The host C compiler: ``$CC`` semantics are kept simple, ``cc`` then ``gcc``."""
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    raise K2GenError("compiler", "a C compiler (cc, gcc or clang) on PATH", None)


def calib_source(prefix: str, generated_dir: Path = GENERATED_DIR) -> Path:
    """``<prefix>_calib.c``: the default calibration, in a translation unit of its own."""
    return generated_dir / prefix / f"{prefix}_calib.c"


def controller_sources(prefix: str, generated_dir: Path = GENERATED_DIR) -> list[Path]:
    """The C sources of the controller in ``generated/<prefix>/`` (not its ``test/``)."""
    folder = generated_dir / prefix
    sources = sorted(folder.glob("*.c"))
    if not sources:
        raise K2GenError("controller", f"a generated folder with C sources at {folder}", prefix)
    return sources


def build_dir_for(generated_dir: Path) -> Path:
    """Where a generated folder's libraries are built.

    ``build/`` for the built-in ``generated/``; beside any other (a ``--model`` folder), so
    that its libraries never replace the built-in ones.
    """
    return (BUILD_DIR if generated_dir.resolve() == GENERATED_DIR.resolve()
            else generated_dir.parent / f"{generated_dir.name}-build")


def build_shared(prefix: str, generated_dir: Path = GENERATED_DIR,
                 build_dir: Path = BUILD_DIR) -> Path:
    """Compile ``generated/<prefix>/*.c`` into ``build/<prefix>/lib<prefix>.so``.

    Rebuilds only when a source is newer than the library.
    """
    sources = controller_sources(prefix, generated_dir)
    out = build_dir / prefix / f"lib{prefix}.so"
    if out.exists() and all(out.stat().st_mtime >= s.stat().st_mtime for s in sources):
        return out
    out.parent.mkdir(parents=True, exist_ok=True)
    # parallel test workers may build the same library at once: each builds its own file
    # and renames it into place, so a library that exists is always complete
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    cmd = [compiler(), *COMMON_FLAGS, *WARNING_FLAGS, *SHARED_FLAGS,
           *map(str, sources), "-o", str(tmp), "-lm"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:  # an edited or foreign source: the compiler's first error
        tmp.unlink(missing_ok=True)
        errors = [ln for ln in done.stderr.splitlines() if "error" in ln]
        raise K2GenError(f"{generated_dir / prefix}", f"C sources {compiler()} compiles",
                         (errors or done.stderr.splitlines() or ["no output"])[0])
    os.replace(tmp, out)
    return out
