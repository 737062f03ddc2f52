from __future__ import annotations

import math

import jinja2
import pytest

from k2gen.codegen.context import c_literal, header_context
from k2gen.codegen.render import render
from k2gen.controllers import get_spec
from k2gen.errors import K2GenError


def test_literals_are_shortest_exact() -> None:
    assert c_literal(389.9676, "double") == "389.9676"
    assert float(c_literal(0.1, "float")[:-1]) == pytest.approx(0.1)
    assert c_literal(0.1, "float").endswith("f")


@pytest.mark.parametrize("value", [math.nan, math.inf])
def test_non_finite_constant_is_an_error(value) -> None:
    with pytest.raises(K2GenError, match="constant"):
        c_literal(value, "double")


def test_too_large_for_float32_is_an_error() -> None:
    with pytest.raises(K2GenError, match="float32"):
        c_literal(1e300, "float")


def test_templates_refuse_a_missing_name() -> None:
    ctx = header_context(get_spec("k2_ampc"))
    del ctx["prefix"]
    with pytest.raises(jinja2.UndefinedError):
        render("k2_ctrl.h.jinja", ctx)


def test_header_lists_every_calibration_field_with_unit_and_range() -> None:
    spec = get_spec("k2_ampc")
    header = render("k2_ctrl.h.jinja", header_context(spec))
    for f in spec.calib:
        assert f"k2_ampc_real {f.name}; /* {f.unit}, {f.allowed()}" in header
