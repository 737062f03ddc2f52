"""The C contract in the vehicle (docs/requirements.md §10): a calibration tool's torn writes and
broken relations never move the clutch, an invalid calibration that persists ramps the current
to 0 mA, and a state with a NaN, an infinity or an entry out of range restarts cleanly.

Every controller of the catalogue and its float32 twin, on a 20 bar hold of the single-model
plant. A torn field is bridged by the last valid calibration, so the command is the one of the
run without the write, sample for sample.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from k2gen.actuator.model import SINGLE_MODEL
from k2gen.actuator.plant import Plant
from k2gen.controllers import catalogue
from k2gen.native.ffi import CController

P_HOLD_BAR = 20.0
SETTLE_SAMPLES = 400
CALIB_INVALID, SAFE_REACTION, RESTARTED = 4, 8, 16
PREFIXES = catalogue.prefixes()


class Hold:
    """A controller settled on a 20 bar hold, and its plant, to start every case from."""

    def __init__(self, prefix: str) -> None:
        self.ctrl = CController(prefix)
        self.plant = Plant(SINGLE_MODEL)
        for _ in range(SETTLE_SAMPLES):
            self.plant.step(self.ctrl.step(self.plant.measure(), P_HOLD_BAR)[0])
        self.snap, self.plant0 = self.ctrl.snapshot(), copy.deepcopy(self.plant)
        self.calibration = dict(self.ctrl.calibration)
        self.ramp_ma = self.calibration["safe_ramp_ma_per_s"] * self.ctrl.spec.limits.ts_s

    def run(self, writes: dict[int, dict[str, float]], n: int) -> tuple[np.ndarray, ...]:
        """``n`` samples from the settled hold; ``writes[k]`` is written before sample k."""
        self.ctrl.restore(self.snap)
        self.ctrl.set_calibration(self.calibration, validate=False)
        plant = copy.deepcopy(self.plant0)
        u, p, status = np.zeros(n), np.zeros(n), np.zeros(n, dtype=np.int64)
        for k in range(n):
            if k in writes:
                self.ctrl.set_calibration(writes[k], validate=False)
            u[k], status[k] = self.ctrl.step(plant.measure(), P_HOLD_BAR)
            plant.step(u[k])
            p[k] = plant.p_bar
        return u, p, status


@pytest.fixture(scope="module", params=PREFIXES)
def hold(request) -> Hold:
    return Hold(request.param)


def _torn_values(field) -> list[float]:
    """NaN, both infinities and a finite value outside the field's range."""
    span = max(1.0, field.hi - field.lo) if math.isfinite(field.hi - field.lo) else 1.0
    outside = field.hi + span if math.isfinite(field.hi) else field.lo - span
    return [math.nan, math.inf, -math.inf, outside]


@pytest.mark.parametrize("samples", [1, 5, 20])
def test_a_torn_field_never_moves_the_clutch(hold: Hold, samples: int) -> None:
    u0, p0, s0 = hold.run({}, samples + 30)
    assert not s0.any()
    for field in hold.ctrl.spec.calib:
        for value in _torn_values(field):
            u, p, status = hold.run({0: {field.name: value},
                                     samples: {field.name: hold.calibration[field.name]}},
                                    samples + 30)
            assert np.array_equal(u, u0), (field.name, value)
            assert np.max(np.abs(p - p0)) <= 0.5
            if field.name in hold.ctrl.spec.init_only:  # read by init only: no step reads it
                assert not status.any()
            else:
                assert np.all(status[:samples] & CALIB_INVALID) and not status[samples:].any()


def _relation_moves(spec, cal: dict[str, float]) -> list[tuple[str, str, float, float]]:
    """For each relation lower < upper and each order: the first field's and the second's
    new values, the first written alone breaking the relation where its range allows."""
    fields = {f.name: f for f in spec.calib}
    moves = []
    for cc in spec.cross_checks:
        if cc.lower in spec.init_only or cc.upper in spec.init_only:
            continue
        lo_f, hi_f = fields[cc.lower], fields[cc.upper]
        l0, u0 = cal[cc.lower], cal[cc.upper]
        # lower first: up to the upper's value if its range allows (broken), the upper above
        l1 = u0 if lo_f.contains(u0) else (l0 + lo_f.hi) / 2
        moves.append((cc.lower, cc.upper, l1, (max(u0, l1) + hi_f.hi) / 2))
        # upper first: down to the lower's value if its range allows (broken), the lower below
        u1 = l0 if hi_f.contains(l0) else (u0 + hi_f.lo) / 2
        moves.append((cc.upper, cc.lower, u1, (lo_f.lo + min(l0, u1)) / 2))
    return moves


@pytest.mark.parametrize("gap", [1, 4])
def test_two_fields_written_one_after_the_other_in_either_order(hold: Hold, gap: int) -> None:
    spec = hold.ctrl.spec
    moves = _relation_moves(spec, hold.calibration)
    assert len(moves) == 2 * len([c for c in spec.cross_checks if c.lower not in spec.init_only
                                  and c.upper not in spec.init_only])
    for first, second, v1, v2 in moves:
        final = {**hold.calibration, first: v1, second: v2}
        assert spec.calib_ok(final), (first, second)
        u, p, status = hold.run({0: {first: v1}, gap: {second: v2}}, gap + 40)
        _, p_at_once, _ = hold.run({gap: {first: v1, second: v2}}, gap + 40)
        assert np.max(np.abs(p - p_at_once)) <= 0.5, (first, second)
        broken = not spec.calib_ok({**hold.calibration, first: v1})
        assert bool(np.all(status[:gap] & CALIB_INVALID)) == broken
        assert not np.any(status[gap:] & CALIB_INVALID)
        assert np.all(np.abs(np.diff(u[:gap + 1])) <= 0.5 * spec.limits.u_max_ma)


def test_a_persistent_invalid_calibration_ramps_the_current_to_zero(hold: Hold) -> None:
    hold_samples = round(hold.calibration["calib_hold_s"] / hold.ctrl.spec.limits.ts_s)
    n_ramp = int(hold.ctrl.spec.limits.u_max_ma / hold.ramp_ma) + 10
    u0, _, _ = hold.run({}, hold_samples)
    end = hold_samples + n_ramp
    u, p, status = hold.run({0: {"est_deadband_bar": math.nan},
                             end: {"est_deadband_bar": hold.calibration["est_deadband_bar"]}},
                            end + 600)
    assert np.array_equal(u[:hold_samples], u0)  # bridged first
    assert np.all(status[:end] & CALIB_INVALID)
    assert not np.any(status[:hold_samples] & SAFE_REACTION)
    assert np.all(status[hold_samples + 1:end] & SAFE_REACTION)
    assert u[end - 1] == 0.0  # reached 0 mA by the documented ramp
    du = np.abs(np.diff(u[:end]))
    assert np.all(du[hold_samples - 1:] <= hold.ramp_ma * (1 + 1e-6))  # never a jump
    # valid again: from the closed valve the law takes over as at start-up, back to the hold
    assert not np.any(status[end:] & (CALIB_INVALID | SAFE_REACTION))
    assert np.max(p[end:]) <= 1.1 * P_HOLD_BAR and abs(p[-1] - P_HOLD_BAR) <= 0.05 * P_HOLD_BAR


def _faults(spec) -> list[tuple[str, float]]:
    names = [s.name for s in spec.state]
    faults = [(names[0], math.nan), (names[len(names) // 2], math.inf),
              (names[-1], -math.inf), ("p_prev", math.nan)]
    faults += [(s.name, s.hi + 1.0) for s in spec.state if math.isfinite(s.hi)]
    faults += [(s.name, s.lo - 1.0) for s in spec.state if math.isfinite(s.lo)]
    return faults


def test_a_broken_state_restarts_cleanly_without_a_jump(hold: Hold) -> None:
    spec = hold.ctrl.spec
    for name, value in _faults(spec):
        hold.ctrl.restore(hold.snap)
        hold.ctrl.set_calibration(hold.calibration, validate=False)
        plant = copy.deepcopy(hold.plant0)
        u_prev, _ = hold.ctrl.step(plant.measure(), P_HOLD_BAR)
        plant.step(u_prev)
        hold.ctrl.set_state_entry(name, value)
        statuses = []
        for _ in range(1500):
            u, status = hold.ctrl.step(plant.measure(), P_HOLD_BAR)
            assert math.isfinite(u) and 0.0 <= u <= spec.limits.u_max_ma
            assert abs(u - u_prev) <= hold.ramp_ma * (1 + 1e-6), (name, len(statuses), u, u_prev)
            statuses.append(status)
            u_prev = u
            plant.step(u)
        assert statuses[0] & RESTARTED, name
        assert not any(s & RESTARTED for s in statuses[1:]), name
        assert np.all(np.isfinite(hold.ctrl.state))
        assert abs(plant.p_bar - P_HOLD_BAR) <= 0.05 * P_HOLD_BAR, (name, plant.p_bar)
