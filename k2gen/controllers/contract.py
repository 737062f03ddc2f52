"""The C contract around the step function, in Python: what ``<prefix>_step`` does besides it.

The generated C (``templates/k2_ctrl.c.jinja``) reads the calibration once per sample into the
slot that does not hold the last valid one, goes on with the last calibration that was whole
and valid while the one read is not, starts the safe reaction (the current ramped to 0 mA)
when that lasts beyond ``calib_hold_s``, restarts a state that holds a NaN, an infinity or an
entry outside its range, and moves the command back to the law's at no more than
``safe_ramp_ma_per_s`` after either. :class:`Contract` does the same, operation for operation
in float64, so that the Python reference equals the float64 C bit for bit.
"""

from __future__ import annotations

import functools
import operator
from array import array
from collections.abc import Mapping
from dataclasses import dataclass, field

from k2gen.controllers.front_end_fields import STATUS_BITS
from k2gen.controllers.spec import ControllerSpec

_BIT = {b.name: 1 << b.bit for b in STATUS_BITS}
#: status bits the contract sets itself (bit 2 also comes from the step function while no
#: valid calibration has been seen since init)
CALIB_INVALID, CALIB_SAFE_REACTION, STATE_RESTARTED = (
    _BIT["CALIB_INVALID"], _BIT["CALIB_SAFE_REACTION"], _BIT["STATE_RESTARTED"])
#: the C's saturating sample counter
COUNTER_MAX = 0xFFFFFFFF


@dataclass
class Contract:
    """The contract's part of one controller instance's state, and its decisions per sample."""

    spec: ControllerSpec
    valid: dict[str, float] | None = None  # the last calibration that was whole and valid
    invalid_n: int = 0
    limit: bool = False
    limit_n: int = 0
    u_sent: float = 0.0
    _bounds: list[tuple[int, float, float]] = field(default_factory=list)
    # the calibration checked last, its values' key and its verdict: a tool writes rarely, so
    # most samples read the same values again, and comparing them costs far less than the checks
    _checked: dict[str, float] | None = None
    _checked_key: tuple | None = None
    _checked_ok: bool = False

    def __post_init__(self) -> None:
        self._bounds = [(i, s.lo, s.hi) for i, s in enumerate(self.spec.state) if s.bounded]

    def init(self, calibration: Mapping[str, float]) -> dict[str, float]:
        """``<prefix>_init``'s part: the calibration init reads, the flags reset."""
        read, ok = self._checked_read(calibration)
        self.valid = read if ok else None
        self.invalid_n, self.limit, self.limit_n, self.u_sent = 0, False, 0, 0.0
        return read

    def read(self, calibration: Mapping[str, float]) -> tuple[dict[str, float], float, int]:
        """Read the calibration of a sample: the one to use, its calib_ok input, status bits."""
        read, ok = self._checked_read(calibration)
        status = 0
        if ok:
            self.valid, self.invalid_n = read, 0
        else:
            status |= CALIB_INVALID
            self.invalid_n = min(self.invalid_n + 1, COUNTER_MAX)
        if self.valid is None:
            return read, 0.0, status
        return self.valid, 1.0, status

    def _checked_read(self, calibration: Mapping[str, float]) -> tuple[dict[str, float], bool]:
        """A copy of ``calibration`` and ``spec.calib_ok`` of it, checked again only on a change.

        The checks compare the values alone, so the same values (:func:`_values_key`) give
        the same verdict. Unchanged, the copy checked before is handed on: its identity
        tells a caller the calibration did not change.
        """
        read = dict(calibration)
        key = _values_key(read)
        if key is None or key != self._checked_key:
            self._checked, self._checked_key = read, key
            self._checked_ok = self.spec.calib_ok(read)
        return self._checked, self._checked_ok

    def state_ok(self, x: list[float]) -> bool:
        """Every entry finite and inside its range, and the last command a valid one.

        As the C: the entries summed in order, and the sum minus itself is 0 only when no
        entry is NaN or infinite and the sum does not overflow (a broken state either way).
        """
        u_max = self.spec.limits.u_max_ma
        total = functools.reduce(operator.add, x)
        return (total - total == 0.0 and 0.0 <= self.u_sent <= u_max
                and all(lo <= x[i] <= hi for i, lo, hi in self._bounds))

    def restarted(self, use: Mapping[str, float]) -> None:
        """A restart of the state: the command sent last kept if valid, the rate limited."""
        if not 0.0 <= self.u_sent <= self.spec.limits.u_max_ma:
            self.u_sent = 0.0
        self.limit = True
        self.limit_n = int(use["restart_s"] / self.spec.limits.ts_s)

    def command(self, u_law: float, use: Mapping[str, float], status: int) -> tuple[float, int]:
        """The command sent and the status bits, from the law's command."""
        ts = self.spec.limits.ts_s
        step_ma = use["safe_ramp_ma_per_s"] * ts
        react = (status & CALIB_INVALID and self.valid is not None
                 and float(self.invalid_n) * ts > use["calib_hold_s"])
        u = u_law
        if react:
            u = self.u_sent - step_ma if self.u_sent - step_ma > 0.0 else 0.0
            self.limit = True
            status |= CALIB_SAFE_REACTION
        elif self.limit:
            if self.u_sent > 0.0:  # from a closed valve at once, as at start-up
                lo, hi = self.u_sent - step_ma, self.u_sent + step_ma
                u = lo if u_law < lo else (hi if u_law > hi else u_law)
            if self.limit_n > 0:
                self.limit_n -= 1
            elif u == u_law:
                self.limit = False
        self.u_sent = u
        return u, status


def _values_key(values: Mapping[str, float]) -> tuple | None:
    """The names and the float64 bytes of ``values``: equal only for the very same numbers.

    Bytes, not ``==``: -0.0 equals 0.0 and a NaN equals nothing, but the C copies each bit of
    a field that is written, so a calibration counts as unchanged only when every bit is the
    same. None when a value is no number (then it is checked as it comes).
    """
    try:
        return tuple(values), array("d", values.values()).tobytes()
    except TypeError:
        return None
