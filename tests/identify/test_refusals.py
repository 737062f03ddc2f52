"""Identification refuses what it cannot identify: one line naming the reason and the fix."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from k2gen.actuator.model import SINGLE_MODEL
from k2gen.actuator.plant import Perturbations, Plant
from k2gen.cli import main
from k2gen.errors import K2GenError, RefusedFitError
from k2gen.identify.admissible import check_fit, excitation_of
from k2gen.identify.excitation import plant_log
from k2gen.identify.logs import log_from_arrays, noise_sigma, read_log, write_csv
from tests.identify.conftest import BENCH, excitation, write_log


def _run(capsys, *argv):
    code = main(["identify", *map(str, argv)])
    cap = capsys.readouterr()
    return code, cap.err.strip().splitlines()


def _ramping_pressure_at_constant_current(path, n=4000):
    """The issue's log: 100 mA throughout while the pressure ramps (a pure integrator fits)."""
    t = np.arange(n) * 1e-3
    write_csv(path, {"t_s": t, "u_ma": np.full(n, 100.0), "p_bar": np.linspace(0.0, 20.0, n)})
    return path


def test_constant_current_with_a_ramping_pressure_is_refused(tmp_path, capsys) -> None:
    log = _ramping_pressure_at_constant_current(tmp_path / "flat.csv")
    out = tmp_path / "v.toml"
    code, err = _run(capsys, log, "--out", out)
    assert code == 2 and len(err) == 1, err
    assert "1 level(s), 0 change(s)" in err[0] and "staircase" in err[0], err
    assert not out.exists()


def test_a_single_pulse_cannot_identify_three_regions(tmp_path, capsys) -> None:
    n = 3000
    t = np.arange(n) * 1e-3
    u = np.where((t > 0.5) & (t < 1.5), 800.0, 0.0)
    p = np.convolve(np.maximum(u - 370.0, 0.0) * 0.002, 0.97 ** np.arange(n))[:n]
    write_csv(tmp_path / "pulse.csv", {"t_s": t, "u_ma": u, "p_bar": p})
    code, err = _run(capsys, tmp_path / "pulse.csv", "--bands", "5,20", "--out",
                     tmp_path / "v.toml")
    assert code == 2 and len(err) == 1
    assert "excites 3 region(s): at least 7 distinct levels and 10 changes" in err[0]
    assert "2 level(s), 2 change(s)" in err[0]


def test_p_max_below_the_logs_peak_is_refused(tmp_path, capsys) -> None:
    plant = Plant(replace(SINGLE_MODEL, name="v"), BENCH)
    u = excitation() * 0.7   # peaks near 20 bar on the single model
    log = plant_log(plant, u, "peak20.csv")
    assert 15.0 < log.p_bar.max() < 25.0
    write_log(tmp_path / log.source, log)
    code, err = _run(capsys, tmp_path / log.source, "--p-max", "10", "--out",
                     tmp_path / "v.toml")
    assert code == 2 and len(err) == 1, err
    assert err[0].startswith("k2gen identify: error: --p-max = 10.0 is invalid")
    assert f"--p-max {int(np.ceil(log.p_bar.max()))} or more" in err[0]


def test_a_full_scale_is_passed_by_noise_only() -> None:
    rng = np.random.default_rng(1)
    n = 2000
    t = np.arange(n) * 1e-3
    u = np.repeat([0.0, 500.0, 1000.0, 300.0], n // 4)
    noisy = u + rng.normal(0.0, 2.0, n)
    # +- 5 deviations of the estimated noise: accepted, clamped as the plant clamps
    log = log_from_arrays("noisy", t, np.clip(noisy, -5.0, None), np.zeros(n), 1000.0)
    assert log.u_ma.max() == 1000.0 and log.u_ma.min() == 0.0
    assert noise_sigma(noisy) == pytest.approx(2.0, rel=0.15)
    with pytest.raises(K2GenError, match="--u-max"):
        log_from_arrays("over", t, np.where(u == 1000.0, 1030.0, u), np.zeros(n), 1000.0)


def test_the_bench_logs_are_exciting_enough() -> None:
    levels, changes = excitation_of(excitation(), 1000.0)
    assert levels >= 7 and changes >= 10


def test_a_time_constant_beyond_a_fifth_of_the_log_is_refused() -> None:
    # 0.3 s of a valve whose time constant is 163 ms: longer than 0.06 s
    log = plant_log(Plant(SINGLE_MODEL, Perturbations()), excitation()[:300], "short.csv")
    with pytest.raises(RefusedFitError, match=r"time constant.*at most 0.2 of the log"):
        check_fit(SINGLE_MODEL, log)
    check_fit(SINGLE_MODEL, plant_log(Plant(SINGLE_MODEL, Perturbations()), excitation()))


def test_a_refused_fit_exits_3_and_writes_nothing(tmp_path, capsys) -> None:
    # a slow valve (time constant 2 s) on 7.5 s of steps: the fit finds it, and it is
    # longer than a fifth of the log
    slow = replace(SINGLE_MODEL, regions=(replace(SINGLE_MODEL.regions[0], pole=0.9995,
                                                  gain_bar_per_ma=0.00003),))
    log = plant_log(Plant(slow, BENCH), excitation()[:7500], "slow.csv")
    write_log(tmp_path / log.source, log)
    out = tmp_path / "v.toml"
    code, err = _run(capsys, tmp_path / log.source, "--out", out, "--max-delay", "0")
    assert code == 3 and len(err) == 1, err
    assert err[0].startswith("k2gen identify: refused: region[0] time constant"), err
    assert "log a longer record" in err[0]
    assert not out.exists()


def _mdf(path, groups) -> None:
    """An MDF 4.10 file of ``groups``: each a dict name -> samples, on a 1 ms time base."""
    from asammdf import MDF, Signal

    mdf = MDF(version="4.10")
    for channels in groups:
        n = len(next(iter(channels.values())))
        t = np.arange(n) * 1e-3
        mdf.append([Signal(np.asarray(v), t, name=k,
                           encoding="utf-8" if np.asarray(v).dtype.kind == "S" else None)
                    for k, v in channels.items()])
    mdf.save(str(path), overwrite=True)
    mdf.close()


@pytest.mark.parametrize("case", ["text pressure", "current in two groups", "truncated"])
def test_an_mdf_log_identify_cannot_read_is_one_line_naming_it(case, tmp_path, capsys) -> None:
    u = np.linspace(0.0, 900.0, 200)
    p = np.linspace(0.0, 20.0, 200)
    path = tmp_path / "log.mf4"
    if case == "text pressure":
        _mdf(path, [{"u_ma": u, "p_bar": np.array([b"ab"] * 200)}])
    elif case == "current in two groups":
        _mdf(path, [{"u_ma": u, "p_bar": p}, {"u_ma": u}])
    else:
        _mdf(path, [{"u_ma": u, "p_bar": p}])
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    assert main(["identify", str(path), "--out", str(tmp_path / "m.toml")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    expected = {"text pressure": "--output channel", "current in two groups": "--input channel",
                "truncated": "a readable ASAM MDF file"}[case]
    assert expected in err
    assert not (tmp_path / "m.toml").exists()


def test_a_csv_with_a_byte_order_mark_reads_as_without(tmp_path) -> None:
    t = np.arange(10) * 1e-3
    columns = {"t_s": t, "u_ma": np.full(10, 500.0), "p_bar": np.linspace(0.0, 5.0, 10)}
    plain = write_csv(tmp_path / "plain.csv", columns)
    marked = tmp_path / "marked.csv"  # as a spreadsheet's UTF-8 export writes it
    marked.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes())
    a, b = read_log(plain), read_log(marked)
    assert np.array_equal(a.p_bar, b.p_bar) and np.array_equal(a.t_s, b.t_s)


def test_a_wild_pressure_cell_is_refused_by_its_line(tmp_path) -> None:
    p = np.linspace(0.0, 5.0, 10)
    p[4] = 1e308  # finite, but the fit's sums overflowed on it and --p-max was suggested so
    path = write_csv(tmp_path / "log.csv", {"t_s": np.arange(10) * 1e-3,
                                            "u_ma": np.full(10, 500.0), "p_bar": p})
    with pytest.raises(K2GenError) as exc:
        read_log(path)
    assert exc.value.field == "log.csv: p_bar at line 6"


def test_a_model_written_over_its_own_log_is_refused(tmp_path, capsys) -> None:
    path = write_csv(tmp_path / "log.csv", {"t_s": np.arange(10) * 1e-3,
                                            "u_ma": np.full(10, 500.0),
                                            "p_bar": np.linspace(0.0, 5.0, 10)})
    before = path.read_bytes()
    assert main(["identify", str(path), "--out", str(path)]) == 2
    assert "--out" in capsys.readouterr().err
    assert path.read_bytes() == before


def test_a_gain_beyond_the_controllers_range_exits_3(tmp_path, capsys) -> None:
    # a valve of 20 mA full scale, logged in mA: 2 bar/mA per sample, twice what a model
    # file takes (the fit searches to 10 and wrote nothing, with a K2GenError, before)
    from k2gen.identify.excitation import current_steps

    u = 19.0 + current_steps(1e-3, u_max_ma=1.0)  # 19 .. 20 mA: the dead zone is 19.2
    p = np.zeros_like(u)
    for k in range(1, len(u)):
        p[k] = 0.97 * p[k - 1] + 2.0 * max(0.0, u[k - 1] - 19.2)
    log = write_csv(tmp_path / "log.csv", {"t_s": np.arange(len(u)) * 1e-3, "u_ma": u,
                                           "p_bar": p})
    out = tmp_path / "v.toml"
    code, err = _run(capsys, log, "--out", out, "--u-max", 20, "--p-max", 60)
    assert code == 3 and len(err) == 1, err
    assert "region[0] gain, bar/mA" in err[0] and not out.exists()
