"""`k2gen identify` and `codegen --model`: bad input is one line, exit 2, no file written."""

from __future__ import annotations

import numpy as np
import pytest

from k2gen.actuator.model import read_model_file
from k2gen.cli import main
from k2gen.identify.logs import write_csv
from tests.identify.conftest import THREE_REGION_MODEL


def _identify(capsys, *argv):
    code = main(["identify", *map(str, argv)])
    return code, capsys.readouterr()


def _csv(path, n=400, **override):
    t = np.arange(n) * 1e-3
    u = np.where((t > 0.05) & (t < 0.25), 700.0, 0.0)
    p = np.convolve(np.maximum(u - 370.0, 0.0) * 0.002, 0.97 ** np.arange(n))[:n]
    cols = {"t_s": t, "u_ma": u, "p_bar": p}
    cols.update(override)
    write_csv(path, cols)
    return path


@pytest.mark.parametrize("case,expect", [
    ("missing column", "--input column = 'u_ma'"),
    ("nan", "p_bar at line 12"),
    ("inf", "u_ma at line 7"),
    ("time back", "t_s at line 22"),
    ("jitter", "uniform sampling"),
    ("too short", "samples"),
    ("dead zone only", "leaves the dead zone"),
    ("current range", "0 <= current <= u_max"),
])
def test_bad_logs_are_one_line_exit_2_and_no_model_file(tmp_path, capsys, case, expect):
    n = 400
    t = np.arange(n) * 1e-3
    path = tmp_path / "log.csv"
    if case == "missing column":
        write_csv(path, {"t_s": t, "current": np.zeros(n), "p_bar": np.zeros(n)})
    elif case == "nan":
        p = np.zeros(n)
        p[10] = np.nan
        _csv(path, p_bar=p)
    elif case == "inf":
        u = np.zeros(n)
        u[5] = np.inf
        _csv(path, u_ma=u)
    elif case == "time back":
        tt = t.copy()
        tt[20] = tt[19]
        _csv(path, t_s=tt)
    elif case == "jitter":
        tt = t.copy()
        tt[200:] += 0.2e-3
        _csv(path, t_s=tt)
    elif case == "too short":
        _csv(path, n=100)
    elif case == "dead zone only":
        _csv(path, u_ma=np.full(n, 200.0), p_bar=np.zeros(n))
    elif case == "current range":
        u = np.zeros(n)
        u[3] = 1200.0
        _csv(path, u_ma=u)
    out = tmp_path / "valve.toml"
    code, cap = _identify(capsys, path, "--out", out)
    assert code == 2
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and expect in lines[0], cap.err
    assert not out.exists() and not list(tmp_path.glob(".valve.toml*"))


def test_missing_mdf_channel_names_it(bench_logs, tmp_path, capsys) -> None:
    steps, _ = bench_logs["three"]
    code, cap = _identify(capsys, steps, "--output", "p_clutch", "--out", tmp_path / "v.toml")
    assert code == 2 and "--output channel = 'p_clutch'" in cap.err


def test_poor_fit_exits_3_and_writes_nothing_unless_forced(bench_logs, tmp_path, capsys):
    steps, ramp = bench_logs["three"]
    out = tmp_path / "v.toml"
    args = [steps, "--validate", ramp, "--regions", "1", "--out", out, "--min-fit", "99.5"]
    code, cap = _identify(capsys, *args)
    assert code == 3 and "below --min-fit" in cap.err and "| validation |" in cap.out
    assert not out.exists()
    code, _ = _identify(capsys, *args, "--force", "--report", tmp_path / "rep")
    assert code == 0 and out.exists()
    assert (tmp_path / "rep" / "report.md").is_file()
    assert (tmp_path / "rep" / "validation.png").stat().st_size > 10_000


def test_identify_then_codegen_names_the_model_file(bench_logs, tmp_path, capsys) -> None:
    from k2gen.actuator.model_file import file_sha256

    steps, ramp = bench_logs["three"]
    model_path = tmp_path / "my_valve.toml"
    code, _ = _identify(capsys, steps, "--validate", ramp, "--bands", "5.25,21",
                        "--out", model_path)
    assert code == 0
    model = read_model_file(model_path)
    assert model.name == "my_valve" and len(model.regions) == 3
    assert "validation_nrmse_pct" in model_path.read_text()
    out = tmp_path / "gen"
    assert main(["codegen", "--model", str(model_path), "--out", str(out),
                 "--controllers", "k2_ampc", "k2_cmpc"]) == 0
    sha = file_sha256(model_path)
    header = (out / "k2_cmpc" / "k2_cmpc.h").read_text()
    assert f"my_valve.toml (model my_valve, SHA-256 {sha})" in header
    assert sha in (out / "k2_cmpc" / "k2_cmpc.a2l").read_text()
    assert sha in (out / "MANIFEST.json").read_text()
    # the derived defaults: the valve bank of both has the file's regions as its one base
    for prefix in ("k2_ampc", "k2_cmpc"):
        source = (out / prefix / f"{prefix}_calib.c").read_text()
        for j, region in enumerate(model.regions):
            assert f"{region.u_dz_ma!r}, /* m0_r{j}_u_dz_ma */" in source
        assert "m1_r0_u_dz_ma" not in source


def test_codegen_model_refuses_generated_and_bad_files(tmp_path, capsys) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(read_bad_model())
    assert main(["codegen", "--model", str(bad), "--out", str(tmp_path / "g")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["k2gen codegen: error: bad.toml: region[1].pole = 1.02 is invalid: allowed "
                   "0 < pole < 1"]
    assert not (tmp_path / "g").exists()
    good = tmp_path / "good.toml"
    from k2gen.actuator.model_file import write_model_file

    write_model_file(THREE_REGION_MODEL, good)
    assert main(["codegen", "--model", str(good)]) == 2
    assert "--out" in capsys.readouterr().err


def read_bad_model() -> str:
    from k2gen.actuator.model_file import model_toml

    return model_toml(THREE_REGION_MODEL).replace("pole = 0.9711", "pole = 1.02")


def test_the_multi_model_bank_follows_the_valve(bench_logs, tmp_path, capsys) -> None:
    from dataclasses import replace

    from k2gen.actuator.model_file import write_model_file

    one = write_model_file(replace(THREE_REGION_MODEL, name="one",
                                   regions=THREE_REGION_MODEL.regions[2:]), tmp_path / "one.toml")
    out = tmp_path / "gen_one"
    assert main(["codegen", "--model", str(one), "--out", str(out)]) == 0
    assert "k2_mmpc, k2_mmpc_f32 left out" in capsys.readouterr().err
    assert (out / "k2_ampc").is_dir() and not (out / "k2_mmpc").exists()
    assert main(["codegen", "--model", str(one), "--out", str(tmp_path / "g2"),
                 "--controllers", "k2_mmpc"]) == 2
    assert "3 regions" in capsys.readouterr().err
    # a three-region valve of its own: the bank's models and thresholds are the file's
    shifted = replace(THREE_REGION_MODEL, name="shifted", regions=(
        replace(THREE_REGION_MODEL.regions[0], p_upper_bar=6.0),
        replace(THREE_REGION_MODEL.regions[1], p_upper_bar=20.0, u_dz_ma=380.0),
        THREE_REGION_MODEL.regions[2]))
    path = write_model_file(shifted, tmp_path / "shifted.toml")
    gen = tmp_path / "gen_shifted"
    assert main(["codegen", "--model", str(path), "--out", str(gen),
                 "--controllers", "k2_mmpc"]) == 0
    header = (gen / "k2_mmpc" / "k2_mmpc.h").read_text()
    assert "switch: pressure thresholds latched above (6, 20 bar)" in header
