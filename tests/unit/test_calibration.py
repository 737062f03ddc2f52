from __future__ import annotations

import math

import pytest

from k2gen.controllers import get_spec
from k2gen.errors import K2GenError

SPEC = get_spec("k2_ampc")


def test_defaults_are_valid_and_match_the_c_default() -> None:
    from k2gen.native.ffi import CController

    ctrl = CController("k2_ampc")
    c_default = ctrl.lib.k2_ampc_calib_default
    for name, value in SPEC.default_calibration().items():
        assert getattr(c_default, name) == value
    assert SPEC.calib_ok(SPEC.default_calibration())


@pytest.mark.parametrize("field,value", [
    ("gamma", 0.0), ("gamma", 1.5), ("gamma", math.nan), ("m0_r0_u_dz_ma", 1000.0),
    ("m1_r2_pole", 1.0), ("move_weight", -1.0), ("ref_pole", math.inf), ("eps_norm", 0.0),
    ("p_meas_max_bar", 10.0), ("lag_pole_3", 1.0), ("switch_ratio", 0.0),
])
def test_out_of_range_field_is_refused_with_its_name_and_range(field, value) -> None:
    with pytest.raises(K2GenError) as exc:
        SPEC.calibration({field: value})
    assert exc.value.field == field
    assert field in str(exc.value) and "allowed" in str(exc.value)


def test_broken_relation_is_refused() -> None:
    with pytest.raises(K2GenError, match="gain_factor_min < gain_factor_max"):
        SPEC.calibration({"gain_factor_min": 1.0, "gain_factor_max": 1.0})
    with pytest.raises(K2GenError, match="m1_r0_p_upper_bar < m1_r1_p_upper_bar"):
        SPEC.calibration({"m1_r0_p_upper_bar": 30.0})
    with pytest.raises(K2GenError, match="cov_init <= cov_max"):
        get_spec("k2_ampc_kf").calibration({"cov_init": 20.0})


def test_unknown_field_is_refused() -> None:
    with pytest.raises(K2GenError, match="gama"):
        SPEC.calibration({"gama": 0.1})


def test_non_number_is_refused() -> None:
    with pytest.raises(K2GenError, match="a number"):
        SPEC.calibration({"gamma": "0.1"})


def test_unknown_controller_is_refused() -> None:
    with pytest.raises(K2GenError, match="controller"):
        get_spec("k2_nope")
