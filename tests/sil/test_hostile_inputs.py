"""Property: whatever the inputs, the command is finite and in range, the status bits say
exactly which input was bad, and the loop recovers once good inputs return."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from k2gen.actuator.model import LIMITS, SINGLE_MODEL, THREE_REGION_MODEL
from k2gen.actuator.plant import Plant
from k2gen.controllers import catalogue
from k2gen.native.ffi import CController

P_MAX, U_MAX, TS = LIMITS.p_max_bar, LIMITS.u_max_ma, LIMITS.ts_s
CTRL = CController("k2_ampc")
P_LO, P_HI = CTRL.calibration["p_meas_min_bar"], CTRL.calibration["p_meas_max_bar"]
CONTROLLERS = {p: CController(p) for p in catalogue.prefixes(shipped_only=True)}


def received(prefix: str, value: float) -> float:
    """The value the controller computes with: a float32 twin rounds its inputs."""
    if catalogue.controller(prefix).real == "double":
        return value
    with np.errstate(over="ignore"):
        return float(np.float32(value))


def is_bad_measurement(prefix: str, p: float) -> bool:
    lo, hi = received(prefix, P_LO), received(prefix, P_HI)
    return not (lo <= received(prefix, p) <= hi)


def is_bad_reference(prefix: str, r: float) -> bool:
    return not (0.0 <= received(prefix, r) <= received(prefix, P_MAX))

bad_measurement = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -1e300]),
    st.floats(max_value=P_LO, exclude_max=True, allow_nan=False, allow_infinity=False),
    st.floats(min_value=P_HI, exclude_min=True, allow_nan=False, allow_infinity=False),
)
bad_reference = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf]),
    st.floats(max_value=0.0, exclude_max=True, allow_nan=False, allow_infinity=False),
    st.floats(min_value=P_MAX, exclude_min=True, allow_nan=False, allow_infinity=False),
)
good_reference = st.floats(min_value=0.0, max_value=P_MAX)
segment = st.tuples(
    st.integers(min_value=1, max_value=400),  # duration, samples
    st.one_of(st.none(), bad_measurement),  # None: the real sensor reading
    st.one_of(good_reference, bad_reference),
)


@settings(max_examples=160, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(segments=st.lists(segment, min_size=1, max_size=8),
       final_frac=st.floats(min_value=0.25, max_value=0.75),
       three_region=st.booleans(), prefix=st.sampled_from(sorted(CONTROLLERS)))
# found by hypothesis: the float32 twin's QP_INCOMPLETE after an infinite reference
@example(segments=[(27, None, math.inf), (2, None, 1.0), (17, None, math.inf)],
         final_frac=0.5, three_region=True, prefix="k2_cmpc_f32")
def test_hostile_sequences(segments, final_frac: float, three_region: bool,
                           prefix: str) -> None:
    # a "bad" value that a float32 twin rounds onto a bound of the plausible range is a
    # plausible stuck sensor to it, not a bad input: that is another test
    assume(all(p_bad is None or is_bad_measurement(prefix, p_bad) for _, p_bad, _ in segments))
    plant = Plant(THREE_REGION_MODEL if three_region else SINGLE_MODEL)
    ctrl = CONTROLLERS[prefix]
    ctrl.reset()
    for n, p_bad, r in segments:
        for _ in range(n):
            reading = plant.measure()
            p_meas = reading if p_bad is None else p_bad
            u, status = ctrl.step(p_meas, r)
            assert math.isfinite(u) and 0.0 <= u <= U_MAX
            assert bool(status & 1) == is_bad_measurement(prefix, p_meas)
            assert bool(status & 2) == is_bad_reference(prefix, r)
            assert not status & (4 | 8 | 16 | 256)  # no calibration fault, restart, solver fault
            plant.step(u)
    # good inputs again: back within 5 % of the reference within 300 ms
    r_final = final_frac * P_MAX
    # a float32 twin's rounding can leave a QP row a few 1e-6 over its bound that no step
    # removes: QP_INCOMPLETE, rare and documented (docs/cmpc.md), the move still in range
    incomplete = sum(1 << b.bit for b in ctrl.spec.status_bits if b.name == "QP_INCOMPLETE")
    allowed = incomplete if ctrl.spec.real == "float" else 0
    errors = []
    for k in range(int(0.4 / TS)):
        u, status = ctrl.step(plant.measure(), r_final)
        assert status & ~allowed == 0, status
        plant.step(u)
        if k >= int(0.3 / TS):
            errors.append(abs(plant.p_bar - r_final))
    assert np.max(errors) <= 0.05 * r_final
    assert all(math.isfinite(v) for v in ctrl.state)


@settings(max_examples=120, deadline=None)
@given(data=st.data(), prefix=st.sampled_from(sorted(CONTROLLERS)),
       value=st.one_of(st.sampled_from([math.nan, math.inf, -math.inf]),
                       st.floats(allow_nan=False)),
       p_meas=st.floats(), p_ref=st.floats())
def test_any_calibration_value_gives_a_safe_command(data, prefix: str, value: float,
                                                    p_meas: float, p_ref: float) -> None:
    ctrl, as_before = CController(prefix), CController(prefix)
    field = data.draw(st.sampled_from(ctrl.spec.step_calib_names))
    ctrl.set_calibration({field: value}, validate=False)
    # the C check compares the struct's values with bounds of the same real type
    ok = ctrl.spec.calib_ok({k: received(prefix, v) for k, v in ctrl.calibration.items()})
    for _ in range(3):
        u, status = ctrl.step(p_meas, p_ref)
        u_before, _ = as_before.step(p_meas, p_ref)
        assert math.isfinite(u) and 0.0 <= u <= U_MAX
        assert bool(status & 4) == (not ok)
        if not ok:  # the last valid calibration (the default) goes on
            assert u == u_before


def test_nothing_is_learned_from_a_rejected_measurement() -> None:
    ctrl = CController("k2_ampc")
    plant = Plant(SINGLE_MODEL)
    for _ in range(30):  # transient: the estimator is learning
        u, _ = ctrl.step(plant.measure(), 20.0)
        plant.step(u)
    before = ctrl.outputs()
    u, status = ctrl.step(math.nan, 20.0)
    after_bad = ctrl.outputs()
    assert status == 1
    learnt = ("pole_offset", "gain_factor", "bias_bar")
    assert [after_bad[k] for k in learnt] == [before[k] for k in learnt]
    # the first good sample after a rejection has no valid regressor: still nothing learned
    plant.step(u)
    ctrl.step(plant.measure() + 3.0, 20.0)
    after_first_good = ctrl.outputs()
    assert [after_first_good[k] for k in learnt] == [before[k] for k in learnt]
    assert after_first_good["pred_error"] == 0.0
