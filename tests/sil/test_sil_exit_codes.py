"""`k2gen sil`'s exit code: 1 when a plant makes a controller fail a step, naming the run;
0 on the same plant without the fault; bad input stays 2."""

from __future__ import annotations

import json

import pytest

from k2gen.cli import main


def _sil(capsys, tmp_path, plant: dict | str):
    text = plant if isinstance(plant, str) else json.dumps(plant)
    code = main(["sil", "--controllers", "k2_ampc", "--plant", text,
                 "--out", str(tmp_path / "sil")])
    return code, capsys.readouterr()


def test_a_plant_far_outside_the_envelope_fails_and_names_its_runs(tmp_path, capsys) -> None:
    # 40 ms of dead time (the envelope's is a few samples): the loop overshoots and rings
    code, cap = _sil(capsys, tmp_path, {"base": "single", "pert": {"delay_samples": 40}})
    assert code == 1
    err = cap.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("k2gen sil: 3 run(s) fail the verdict: ")
    for level in (25, 50, 75):
        assert f"k2_ampc on single campaign plant at {level} % (" in err[0]
    assert "never settles in the 5 % band" in err[0]
    summary = (tmp_path / "sil" / "summary.md").read_text()
    assert "Verdict: 0 of 3 judged steps pass" in summary and summary.count("| FAIL: ") == 3


def test_the_same_plant_without_the_fault_passes(tmp_path, capsys) -> None:
    code, cap = _sil(capsys, tmp_path, {"base": "single", "pert": {"delay_samples": 0}})
    assert code == 0, cap.err
    assert "Verdict: 3 of 3 judged steps pass" in (tmp_path / "sil" / "summary.md").read_text()


@pytest.mark.parametrize("plant,expect", [
    ({"base": "single", "pert": {"delay_samples": 5000}}, "--plant delay_samples"),
    ({"base": "nonsense", "pert": {}}, "--plant"),
    ('{"base": "single", "pert":', "--plant"),
])
def test_bad_plants_stay_exit_2(tmp_path, capsys, plant, expect) -> None:
    code, cap = _sil(capsys, tmp_path, plant)
    assert code == 2
    err = cap.err.strip().splitlines()
    assert len(err) == 1 and expect in err[0], cap.err
    assert not (tmp_path / "sil").exists()
