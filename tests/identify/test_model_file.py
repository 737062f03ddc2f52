"""The model file (docs/model-file.md §1): exact layout, validation field by field."""

from __future__ import annotations

import math
import tomllib

import pytest

from k2gen.actuator.model import (
    BUILTIN_DIR,
    SINGLE_MODEL,
    THREE_REGION_MODEL,
    model_from_mapping,
    read_model_file,
)
from k2gen.actuator.model_file import model_toml, write_model_file
from k2gen.errors import K2GenError


def test_builtin_models_are_the_spec_numbers() -> None:
    assert read_model_file(BUILTIN_DIR / "single.toml") is not None
    assert SINGLE_MODEL.regions[0].u_dz_ma == 389.9676
    assert [r.p_upper_bar for r in THREE_REGION_MODEL.regions] == [5.25, 21.0, math.inf]
    assert THREE_REGION_MODEL.regions[2].gain_bar_per_ma == 0.003533


def test_round_trip_and_spec_layout(tmp_path) -> None:
    path = write_model_file(THREE_REGION_MODEL, tmp_path / "m.toml",
                            {"identification_nrmse_pct": 97.1})
    assert read_model_file(path) == THREE_REGION_MODEL
    text = path.read_text()
    assert text.count("[[region]]") == 3 and "[fit]" in text
    assert text.splitlines()[:6] == ['name = "three-region"', "ts_s = 0.001",
                                     "u_max_ma = 1000.0", "p_max_bar = 42.0",
                                     "delay_samples = 0", "lag_s = 0.0"]


def _doc(**edits):
    doc = tomllib.loads(model_toml(THREE_REGION_MODEL))
    for key, value in edits.items():
        if key.startswith("r"):
            k, field = key[1], key[3:]
            if value is None:
                doc["region"][int(k)].pop(field)
            else:
                doc["region"][int(k)][field] = value
        else:
            doc[key] = value
    return doc


@pytest.mark.parametrize("edits,field", [
    ({"r1_pole": 1.0}, "region[1].pole"),
    ({"r0_pole": 0.0}, "region[0].pole"),
    ({"r2_gain_bar_per_ma": -1e-3}, "region[2].gain_bar_per_ma"),
    ({"r0_u_dz_ma": 1000.0}, "region[0].u_dz_ma"),
    ({"r0_u_dz_ma": -1.0}, "region[0].u_dz_ma"),
    ({"r1_p_upper_bar": 4.0}, "regions"),
    ({"r0_p_upper_bar": None}, "region[0].p_upper_bar"),
    ({"r2_p_upper_bar": 50.0}, "region[2].p_upper_bar"),
    ({"ts_s": 0.0}, "ts_s"),
    # beyond these a derived default (a slew per sample, a ramp per second) overflowed
    ({"ts_s": 1e-300}, "ts_s"),
    ({"ts_s": 2.0}, "ts_s"),
    ({"u_max_ma": 1e308}, "u_max_ma"),
    ({"p_max_bar": 1e300}, "p_max_bar"),
    ({"r0_gain_bar_per_ma": 1e300}, "region[0].gain_bar_per_ma"),
    ({"fit": {"identification_nrmse_pct": "abc"}}, "fit.identification_nrmse_pct"),
    ({"delay_samples": 1.5}, "delay_samples"),
    ({"lag_s": -0.001}, "lag_s"),
    ({"colour": "red"}, "colour"),
    ({"r1_pole": "0.97"}, "region[1].pole"),
])
def test_each_bad_field_is_named(edits, field) -> None:
    with pytest.raises(K2GenError) as exc:
        model_from_mapping(_doc(**edits), "v.toml")
    assert exc.value.field == f"v.toml: {field}"


def test_not_toml_is_refused(tmp_path) -> None:
    path = tmp_path / "x.toml"
    path.write_text("name = \n")
    with pytest.raises(K2GenError, match="valid TOML"):
        read_model_file(path)


def test_model_delay_and_lag_act_in_the_plant() -> None:
    from dataclasses import replace

    from k2gen.actuator.plant import Perturbations, Plant

    model = replace(SINGLE_MODEL, delay_samples=2, lag_s=2e-3)
    a, b = Plant(model), Plant(SINGLE_MODEL, Perturbations(delay_samples=2, current_lag_s=2e-3))
    for _ in range(50):
        a.step(900.0)
        b.step(900.0)
        assert a.p_bar == b.p_bar
