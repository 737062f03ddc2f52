"""The integrator's self-test (generated/<prefix>/test/): built as the guide says, it passes on
the host and on big-endian PowerPC, and it fails when it should (-ffast-math, a changed
default); a flush-to-zero FPU fails at most its specials group."""

from __future__ import annotations

import platform
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from k2gen.controllers import catalogue, get_spec
from k2gen.native.build import BUILD_FLAGS, GENERATED_DIR, strict_flags
from tests.conftest import need_tool

PREFIXES = catalogue.prefixes()
#: the fast tier's representatives of the -ffast-math build: one float64, one float32
FAST_MATH_QUICK = ("k2_ampc", "k2_ampc_f32")
MAX_VECTOR_BYTES = 100_000


def _build(prefix: str, exe: Path, folder: Path | None = None, cc: str = "cc",
           flags: tuple[str, ...] = BUILD_FLAGS, extra: tuple[str, ...] = ()) -> Path:
    """The guide's build: ``cc <flags> -I<dir> <dir>/*.c <dir>/test/*.c -lm``."""
    need_tool(cc)
    d = folder or GENERATED_DIR / prefix
    sources = sorted(d.glob("*.c")) + sorted((d / "test").glob("*.c"))
    subprocess.run([cc, *flags, f"-I{d}", *map(str, sources), *extra, "-o", str(exe), "-lm"],
                   check=True, capture_output=True, text=True)
    return exe


def _run(cmd: list[str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("prefix", PREFIXES)
def test_selftest_passes_on_the_host(prefix: str, tmp_path: Path) -> None:
    # the guide's line, and the integrator's stricter warnings on top
    flags = (*BUILD_FLAGS, *strict_flags(get_spec(prefix).real))
    res = _run([str(_build(prefix, tmp_path / "selftest", flags=flags))])
    assert res.returncode == 0, res.stdout
    assert res.stdout == f"{prefix} self-test: PASS (" + res.stdout.split("(", 1)[1]


@pytest.mark.parametrize("prefix", PREFIXES)
def test_vectors_are_bit_patterns_within_size(prefix: str) -> None:
    vectors = GENERATED_DIR / prefix / "test" / f"{prefix}_vectors.h"
    text = vectors.read_text()
    assert vectors.stat().st_size <= MAX_VECTOR_BYTES
    n = int(re.search(r"_VEC_N (\d+)u", text).group(1))
    assert 900 <= n <= 1100
    assert "." not in "".join(re.findall(r"= \{([^}]*)\};", text))  # integers only
    for group in ("steps", "ramps", "calibration change", "torn write", "IEEE specials"):
        assert f'"{group}"' in (vectors.parent / f"{prefix}_selftest.c").read_text()


def _fast_math_fails(prefix: str, tmp_path: Path) -> None:
    flags = tuple("-ffast-math" if f == "-fno-fast-math" else f for f in BUILD_FLAGS)
    res = _run([str(_build(prefix, tmp_path / "selftest_fast", flags=flags))])
    assert res.returncode == 1, res.stdout
    assert res.stdout.startswith(f"{prefix} self-test: FAIL in group ")


@pytest.mark.parametrize("prefix", FAST_MATH_QUICK)
def test_fast_math_build_fails_the_selftest(prefix: str, tmp_path: Path) -> None:
    _fast_math_fails(prefix, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("prefix", [p for p in PREFIXES if p not in FAST_MATH_QUICK])
def test_fast_math_build_fails_every_selftest(prefix: str, tmp_path: Path) -> None:
    _fast_math_fails(prefix, tmp_path)


@pytest.mark.parametrize("prefix", FAST_MATH_QUICK)
def test_selftest_detects_a_changed_default(prefix: str, tmp_path: Path) -> None:
    folder = tmp_path / prefix
    shutil.copytree(GENERATED_DIR / prefix, folder)
    calib = folder / f"{prefix}_calib.c"
    text = calib.read_text()
    first = re.search(r"^    ([-0-9.e]+f?), /\* gamma \*/$", text, re.MULTILINE)
    calib.write_text(text.replace(first.group(0), first.group(0).replace(first.group(1),
                                                                         "0.06", 1)))
    res = _run([str(_build(prefix, tmp_path / "selftest", folder=folder))])
    assert res.returncode == 1
    assert res.stdout.startswith(f"{prefix} self-test: FAIL in group 1 (steps)")


FTZ_SOURCE = """
#include <xmmintrin.h>
/* flush-to-zero and denormals-are-zero, as on a core without subnormals */
__attribute__((constructor)) static void ftz_daz(void) { _mm_setcsr(_mm_getcsr() | 0x8040u); }
"""


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="x86 MXCSR")
@pytest.mark.parametrize("prefix", FAST_MATH_QUICK)
def test_flush_to_zero_fails_at_most_the_specials(prefix: str, tmp_path: Path) -> None:
    ftz = tmp_path / "ftz.c"
    ftz.write_text(FTZ_SOURCE)
    res = _run([str(_build(prefix, tmp_path / "selftest_ftz", flags=BUILD_FLAGS,
                           extra=(str(ftz),)))])
    assert res.returncode == 0 or "FAIL in group 5 (IEEE specials)" in res.stdout, res.stdout


@pytest.mark.slow
@pytest.mark.parametrize("prefix", PREFIXES)
def test_selftest_passes_on_big_endian_powerpc(prefix: str, tmp_path: Path) -> None:
    need_tool("qemu-ppc")
    exe = _build(prefix, tmp_path / "selftest_ppc", cc="powerpc-linux-gnu-gcc",
                 extra=("-static",))
    res = _run(["qemu-ppc", str(exe)])
    assert res.returncode == 0, res.stdout
    assert "self-test: PASS" in res.stdout
