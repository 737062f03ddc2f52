"""The Python reference: the controller's own CasADi function, evaluated by CasADi."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from k2gen.controllers.catalogue import get_spec
from k2gen.controllers.contract import STATE_RESTARTED, Contract
from k2gen.controllers.spec import ControllerSpec


class ReferenceController:
    """Same interface as :class:`k2gen.native.ffi.CController`, evaluated in Python.

    The step function is evaluated by CasADi, the C contract around it (calibration read
    once, the last valid one kept, the safe reaction, a restart of a broken state) by
    :class:`k2gen.controllers.contract.Contract`. The double build of the generated C must
    equal this bit for bit.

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
        self._u_past_1 = names.index("u_past_1")
        self._contract = Contract(self.spec)
        # the calibration vector of the step, built again only when the one in use changes
        self._vector_of: dict[str, float] | None = None
        self._vector: list[float] = []
        self.reset()

    def set_calibration(self, values: Mapping[str, float], validate: bool = True) -> None:
        """Use these calibration values (validated unless told otherwise, as in C)."""
        merged = {**getattr(self, "calibration", {}), **values}
        if validate:
            merged = self.spec.calibration(merged)
        self.calibration = merged

    def _init_state(self, calibration: dict[str, float]) -> np.ndarray:
        return np.asarray(self.spec.init(self.spec.calib_vector(calibration)),
                          dtype=float).ravel()

    def reset(self) -> None:
        """Reset the state from the calibration, as ``<prefix>_init`` does."""
        self._x = self._init_state(self._contract.init(self.calibration))
        self._last: dict[str, float] = {}

    def step(self, p_meas_bar: float, p_ref_bar: float) -> tuple[float, int]:
        """One sample: returns the command in mA and the status bits."""
        use, calib_ok, status = self._contract.read(self.calibration)
        # Python floats: the same float64 sums as numpy's, without its warning on a NaN
        if not self._contract.state_ok(self._x.tolist()):
            self._x = self._init_state(use)
            self._contract.restarted(use)
            status |= STATE_RESTARTED
        if use is not self._vector_of:
            self._vector_of, self._vector = use, self.spec.calib_vector(use)
        res = self.spec.step(self._x, self._vector, calib_ok, p_meas_bar, p_ref_bar)
        self._x = np.asarray(res[0], dtype=float).ravel()
        self._last = {n: float(v) for n, v in zip(self._out_names, res[1:], strict=True)}
        u_law = self._last["u"]
        u, status = self._contract.command(u_law, use, status | int(self._last["status"]))
        if u != u_law:
            self._x[self._u_past_1] = u  # the delay line holds what was sent
        self._last.update(u=u, status=float(status))
        self._last.update({o: float(self._x[i]) for o, i in self._from_state})
        return self._last["u"], int(self._last["status"])

    def outputs(self) -> dict[str, float]:
        """All outputs of the last step."""
        return dict(self._last)

    def set_state_entry(self, name: str, value: float) -> None:
        """Overwrite one entry of the state vector (a memory fault, in tests)."""
        self._x[[s.name for s in self.spec.state].index(name)] = value

    @property
    def state(self) -> list[float]:
        """The state vector after the last call."""
        return list(self._x)
