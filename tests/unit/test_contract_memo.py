"""The Python contract checks a calibration read again unchanged only once: its answer is
always the check's own (``ControllerSpec.calib_ok``), whatever the values."""

from __future__ import annotations

import math

import numpy as np

from k2gen.controllers import get_spec
from k2gen.controllers.contract import Contract


def test_every_read_gets_the_check_s_own_answer() -> None:
    spec = get_spec("k2_cmpc")
    contract = Contract(spec)
    default = spec.default_calibration()
    fields = [f for f in spec.calib if f.name in default]
    rng = np.random.default_rng(7)
    nan = math.nan
    reads = [default, dict(default)]
    for _ in range(400):
        cal = dict(default)
        f = fields[int(rng.integers(len(fields)))]
        # on a bound, one ulp either side, a NaN (twice the same object), -0.0, an infinity
        pick = int(rng.integers(7))
        value = {0: f.lo, 1: f.hi, 2: math.nextafter(f.lo, -math.inf),
                 3: math.nextafter(f.hi, math.inf), 4: nan, 5: -0.0, 6: math.inf}[pick]
        cal[f.name] = value
        reads += [cal, dict(cal)]  # the same values read twice: the second from the memo
    # a numpy scalar equal to a Python float the check tells apart, and an array changed
    # in place between two reads: neither may reuse an answer
    name = next(f.name for f in fields if f.hi == 1.0 and not f.hi_open)
    reads += [{**default, name: np.float64(1.0)}, {**default, name: np.float32(1.0)},
              {**default, name: 1.0000000000000002}]
    arr = np.array(0.5)
    reads += [{**default, name: arr}]
    answers = [contract._calib_ok(r) for r in reads]
    expected = [spec.calib_ok(r) for r in reads]
    arr[...] = 2.0
    answers.append(contract._calib_ok(reads[-1]))
    expected.append(spec.calib_ok(reads[-1]))
    assert answers == expected
    assert True in answers and False in answers
    assert answers[-5:] == [True, True, False, True, False]
