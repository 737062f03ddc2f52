"""The Python reference: the controller's own CasADi function, evaluated by CasADi."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from k2gen.controllers.catalogue import get_spec
from k2gen.controllers.spec import ControllerSpec


class ReferenceController:
    """Same interface as :class:`k2gen.native.ffi.CController`, evaluated in Python.

    The double build of the generated C must equal this bit for bit.

    Examples
    --------
    >>> ref = ReferenceController("k2_ampc")
    >>> u_ma, status = ref.step(0.0, 10.5)
    >>> (round(u_ma, 3), status)
    (1000.0, 0)

    """

    def __init__(self, prefix: str, calibration: Mapping[str, float] | None = None,
                 spec: ControllerSpec | None = None) -> None:
        self.spec = spec or get_spec(prefix)
        self.set_calibration(self.spec.calibration(calibration))
        self._out_names = ("u", "status", *[s.name for s in self.spec.step_outputs])
        names = [s.name for s in self.spec.state]
        self._from_state = [(o, names.index(st)) for o, st in self.spec.outputs_from_state]
        self.reset()

    def set_calibration(self, values: Mapping[str, float], validate: bool = True) -> None:
        """Use these calibration values (validated unless told otherwise, as in C)."""
        merged = {**getattr(self, "calibration", {}), **values}
        if validate:
            merged = self.spec.calibration(merged)
        self.calibration = merged
        self._init_args = [merged[n] for n in self.spec.calib_names]
        self._step_args = [merged[n] for n in self.spec.step_calib_names]
        self._calib_ok = 1.0 if self.spec.calib_ok(merged) else 0.0

    def reset(self) -> None:
        """Reset the state from the calibration, as ``<prefix>_init`` does."""
        self._x = np.asarray(self.spec.init(*self._init_args), dtype=float).ravel()
        self._last: dict[str, float] = {}

    def step(self, p_meas_bar: float, p_ref_bar: float) -> tuple[float, int]:
        """One sample: returns the command in mA and the status bits."""
        res = self.spec.step(self._x, *self._step_args, self._calib_ok, p_meas_bar, p_ref_bar)
        self._x = np.asarray(res[0], dtype=float).ravel()
        self._last = {n: float(v) for n, v in zip(self._out_names, res[1:], strict=True)}
        self._last.update({o: float(self._x[i]) for o, i in self._from_state})
        return self._last["u"], int(self._last["status"])

    def outputs(self) -> dict[str, float]:
        """All outputs of the last step."""
        return dict(self._last)

    @property
    def state(self) -> list[float]:
        """The state vector after the last call."""
        return list(self._x)
