"""Compiler flags in one place, and the host shared library of a generated controller."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from k2gen.errors import K2GenError


def _project_root() -> Path:
    """The checkout k2gen runs from, or the working directory when k2gen is installed."""
    checkout = Path(__file__).resolve().parent.parent
    return checkout if (checkout / "pyproject.toml").is_file() else Path.cwd()


REPO_ROOT = _project_root()
GENERATED_DIR = REPO_ROOT / "generated"
BUILD_DIR = REPO_ROOT / "build"

#: what every build of generated C uses: strict C99, no contraction, no fast-math, so
#: that the double build equals the CasADi reference bit for bit
COMMON_FLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fno-fast-math")
WARNING_FLAGS = ("-Wall", "-Wextra", "-Wpedantic", "-Werror")
SHARED_FLAGS = ("-fPIC", "-shared")


def compiler() -> str:
    """The host C compiler: ``$CC`` semantics are kept simple, ``cc`` then ``gcc``."""
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    raise K2GenError("compiler", "a C compiler (cc, gcc or clang) on PATH", None)


def controller_sources(prefix: str, generated_dir: Path = GENERATED_DIR) -> list[Path]:
    """The C sources of ``generated/<prefix>/``."""
    folder = generated_dir / prefix
    sources = sorted(folder.glob("*.c"))
    if not sources:
        raise K2GenError("controller", f"a generated folder with C sources at {folder}", prefix)
    return sources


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
    cmd = [compiler(), *COMMON_FLAGS, *WARNING_FLAGS, *SHARED_FLAGS,
           *map(str, sources), "-o", str(out), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return out
