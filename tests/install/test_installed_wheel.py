"""An installed k2gen works like a checkout: the wheel in a fresh venv, run from an empty folder.

The wheel is built from this checkout (``pip wheel --no-deps``) and installed with its
dependencies into a venv without the system's site-packages; every command then runs with
an empty working directory, far from the checkout, so that any file k2gen reads beside its
code must come from the wheel (``k2gen.native.shipped``). Two to three minutes, most of it
pip installing the dependencies from its cache.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

CHECKOUT = Path(__file__).resolve().parents[2]
CONTROLLER = "k2_ampc"
#: pip install of the dependencies (numba, casadi, dask, pyarrow, ...), even from its cache
INSTALL_TIMEOUT_S = 1200
RUN_TIMEOUT_S = 600


def _run(cmd: list[str], cwd: Path, env: dict[str, str], timeout_s: float
         ) -> subprocess.CompletedProcess[str]:
    res = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True,
                         timeout=timeout_s, check=False)
    assert res.returncode == 0, (f"{' '.join(cmd)} exited {res.returncode}\n"
                                 f"{res.stdout[-3000:]}\n{res.stderr[-3000:]}")
    return res


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> tuple[Path, Path, dict[str, str]]:
    """The venv's bin folder, an empty working folder, and an environment without the checkout.

    ``PYTHONPATH`` and the caller's venv are dropped from the environment, so that the
    installed package is the one imported.
    """
    root = tmp_path_factory.mktemp("wheel")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(root / "dist"),
          str(CHECKOUT)], root, env, INSTALL_TIMEOUT_S)
    wheel = next((root / "dist").glob("k2gen-*.whl"))
    _run([sys.executable, "-m", "venv", str(root / "venv")], root, env, RUN_TIMEOUT_S)
    bin_dir = root / "venv" / "bin"
    _run([str(bin_dir / "python"), "-m", "pip", "install", "-q", str(wheel)], root, env,
         INSTALL_TIMEOUT_S)
    work = root / "empty"
    work.mkdir()
    return bin_dir, work, env


def test_the_package_imported_is_the_wheel_and_carries_its_c(installed) -> None:
    bin_dir, work, env = installed
    code = ("import k2gen; from k2gen.native.shipped import shipped_path; "
            "print(k2gen.__file__); print(shipped_path('c_harness/batch/batch_step.c')); "
            "print(shipped_path('templates'))")
    lines = _run([str(bin_dir / "python"), "-c", code], work, env, RUN_TIMEOUT_S
                 ).stdout.splitlines()
    site = (bin_dir.parent / "lib").resolve()
    for line in lines:
        assert Path(line).resolve().is_relative_to(site), line
        assert Path(line).exists(), line


def test_a_developer_bench_file_is_one_clear_error_from_the_wheel(installed) -> None:
    bin_dir, work, env = installed
    code = ("from k2gen.errors import K2GenError; from k2gen.native.shipped import shipped_path\n"
            "try:\n    shipped_path('c_harness/bench_main.c')\n"
            "except K2GenError as e:\n    print(e)\n")
    out = _run([str(bin_dir / "python"), "-c", code], work, env, RUN_TIMEOUT_S).stdout
    assert out.startswith("c_harness/bench_main.c = ") and "from a checkout" in out


def test_codegen_sil_and_campaign_run_from_an_empty_folder(installed) -> None:
    bin_dir, work, env = installed
    k2gen = str(bin_dir / "k2gen")
    assert not any(work.iterdir())

    _run([k2gen, "codegen", "--controllers", CONTROLLER, f"{CONTROLLER}_f32"], work, env,
         RUN_TIMEOUT_S)
    for prefix in (CONTROLLER, f"{CONTROLLER}_f32"):
        for suffix in (".c", ".h", ".a2l"):
            assert (work / "generated" / prefix / f"{prefix}{suffix}").is_file()
    assert (work / "generated" / "MANIFEST.json").is_file()

    _run([k2gen, "sil", "--controllers", CONTROLLER, "--out", "out/sil"], work, env,
         RUN_TIMEOUT_S)
    assert (work / "out" / "sil" / "summary.md").is_file()
    assert (work / "out" / "sil" / CONTROLLER / "report.md").is_file()
    assert list((work / "out" / "sil" / CONTROLLER).glob("*.png"))

    _run([k2gen, "campaign", "--controllers", CONTROLLER, "--samples", "8", "--workers", "1",
          "--quiet", "--out", "out/campaign"], work, env, RUN_TIMEOUT_S)
    campaign = work / "out" / "campaign"
    for name in ("results.parquet", "summary.md", f"{CONTROLLER}_maps.png"):
        assert (campaign / name).is_file(), name
    # the batch library was compiled here, from the wheel's batch driver
    assert (work / "build" / "batch" / CONTROLLER / f"lib{CONTROLLER}_batch.so").is_file()
