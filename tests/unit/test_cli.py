from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from k2gen.cli import checks, main

#: the repository's root: files that exist wherever the tests run from
REPO = Path(__file__).resolve().parents[2]


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "k2gen", *args], capture_output=True, text=True)


@pytest.mark.parametrize("args,needle", [
    (("sil", "--controllers", "k2_ampc", "--calib", "gamma=3"), "gamma"),
    (("sil", "--controllers", "k2_ampc", "--calib", "gama=0.1"), "gama"),
    (("sil", "--controllers", "k2_ampc", "--calib", "gamma"), "--calib"),
    (("sil", "--calib", "gamma=0.1"), "--controllers"),
    (("frobnicate",), "invalid choice"),
    # each of these wrote into the current folder, ran everything or raised a traceback
    (("codegen", "--out", ""), "--out"),
    (("sil", "--controllers", "k2_ampc", "--out", ""), "--out"),
    (("sil", "--controllers", "k2_ampc", "--plant", "{}"), "--plant"),
    (("sil", "--controllers", "k2_ampc", "--plant", '{"base": "single", "pert": {"seed": -1}}'),
     "--plant seed"),
    (("sil", "--controllers", "k2_ampc", "--plant", '{"base": "single", "pert": {"seed": "x"}}'),
     "--plant seed"),
    (("codegen-check", "--out", "no/such/folder"), "--out"),
    (("campaign", "--soak-s", "1e12"), "--soak-s"),
    # output paths are checked before minutes of work, not after
    (("cmpc-validation", "--out", str(REPO / "pyproject.toml" / "cmpc.md")), "--out"),
    (("mmpc", "--img", str(REPO / "pyproject.toml")), "--img"),
    (("identify", str(REPO / "README.md"), "--out", str(REPO / "docs")), "--out"),
    (("campaign", "--out", str(REPO / "pyproject.toml" / "x")), "--out"),
    (("identify", str(REPO / "README.md"), "--out", "m.toml", "--u-max", "1e308"), "--u-max"),
    (("build", "--generated", "no/such/folder", "--controllers", "k2_ampc"), "--generated"),
])
def test_bad_input_is_one_line_and_exit_2(args, needle) -> None:
    res = _run(*args)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0]


def test_bad_calibration_file_is_one_line(tmp_path, capsys) -> None:
    bad = tmp_path / "cal.json"
    bad.write_text(json.dumps({"r_w": -5}))
    assert main(["sil", "--controllers", "k2_ampc", "--calib-file", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "r_w" in err[0]
    bad.write_text("{not json")
    assert main(["sil", "--controllers", "k2_ampc", "--calib-file", str(bad)]) == 2


def test_codegen_check_passes_on_the_committed_tree() -> None:
    assert main(["codegen-check"]) == 0


def test_codegen_check_fails_on_a_changed_byte(tmp_path) -> None:
    assert main(["codegen", "--out", str(tmp_path)]) == 0
    header = tmp_path / "k2_ampc" / "k2_ampc.h"
    header.write_text(header.read_text() + " ")
    assert main(["codegen-check", "--out", str(tmp_path)]) == 1


def test_sources_the_compiler_refuses_and_a_readme_not_utf8_are_one_line(tmp_path,
                                                                          capsys) -> None:
    (tmp_path / "gen" / "k2_ampc").mkdir(parents=True)
    (tmp_path / "gen" / "k2_ampc" / "k2_ampc.c").write_text("this is not C\n")
    assert main(["build", "--generated", str(tmp_path / "gen"), "--controllers", "k2_ampc"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--generated" in err[0] and "error" in err[0]
    readme = tmp_path / "README.md"
    readme.write_bytes(b"\xff\xfe not utf-8")
    assert main(["readme", "--out", str(readme)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"--out {readme}" in err[0]
    assert readme.read_bytes() == b"\xff\xfe not utf-8"


def test_another_generated_folder_builds_beside_itself(tmp_path, capsys) -> None:
    from k2gen.native.build import BUILD_DIR, GENERATED_DIR

    shutil.copytree(GENERATED_DIR / "k2_ampc", tmp_path / "gen" / "k2_ampc")
    shipped = BUILD_DIR / "k2_ampc" / "libk2_ampc.so"
    before = shipped.stat().st_mtime_ns if shipped.exists() else None
    assert main(["build", "--generated", str(tmp_path / "gen"), "--controllers", "k2_ampc"]) == 0
    assert (tmp_path / "gen-build" / "k2_ampc" / "libk2_ampc.so").is_file()
    # before, it went to build/ and replaced the built-in controller's library
    assert (shipped.stat().st_mtime_ns if shipped.exists() else None) == before


def test_a_file_to_write_may_be_in_a_folder_yet_to_be_made(tmp_path) -> None:
    assert checks.output_file(str(tmp_path / "new" / "page.md"))
    (tmp_path / "afile").write_text("x")
    for bad in (tmp_path / "afile" / "page.md", tmp_path):
        with pytest.raises(argparse.ArgumentTypeError):
            checks.output_file(str(bad))
    with pytest.raises(argparse.ArgumentTypeError):
        checks.output_dir(str(tmp_path / "afile" / "sub"))
    assert checks.output_dir(str(tmp_path / "new" / "sub"))


def test_a_campaign_refused_for_the_valve_leaves_no_folder(tmp_path, capsys) -> None:
    from k2gen.actuator.model import SINGLE_MODEL
    from k2gen.actuator.model_file import write_model_file

    model = write_model_file(SINGLE_MODEL, tmp_path / "one_region.toml")
    out = tmp_path / "campaign"
    assert main(["campaign", "--controllers", "k2_mmpc", "--model", str(model), "--samples",
                 "2", "--workers", "1", "--quiet", "--out", str(out)]) == 2
    assert "k2_mmpc" in capsys.readouterr().err
    assert not out.exists()
