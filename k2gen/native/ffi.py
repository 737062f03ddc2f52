"""The generated C controller loaded through cffi, behind a small Python object."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import cffi

from k2gen.controllers import get_spec
from k2gen.controllers.spec import ControllerSpec
from k2gen.native.build import GENERATED_DIR, build_dir_for, build_shared


class CController:
    """One instance of a generated controller, in its own state struct.

    Parameters
    ----------
    prefix : str
        Controller prefix, e.g. ``"k2_ampc"``.
    calibration : mapping, optional
        Calibration values; missing fields take the default. Validated first.
    generated_dir : Path
        Where the generated folders are.
    spec : ControllerSpec, optional
        The spec the folder was generated from (``codegen --model``); the built-in one of
        ``prefix`` by default.

    Examples
    --------
    >>> ctrl = CController("k2_ampc")            # doctest: +SKIP
    >>> u_ma, status = ctrl.step(0.0, 10.5)      # doctest: +SKIP

    """

    def __init__(self, prefix: str, calibration: Mapping[str, float] | None = None,
                 generated_dir: Path = GENERATED_DIR, spec: ControllerSpec | None = None
                 ) -> None:
        self.spec = spec or get_spec(prefix)
        self.calibration = self.spec.calibration(calibration)
        self.ffi = cffi.FFI()
        cdef_path = generated_dir / prefix / f"{prefix}.cdef"
        self.ffi.cdef(cdef_path.read_text(encoding="utf-8"))
        self.lib = self.ffi.dlopen(str(build_shared(prefix, generated_dir,
                                                    build_dir_for(generated_dir))))
        self._state = self.ffi.new(f"{prefix}_state *")
        self._calib = self.ffi.new(f"{prefix}_calib *")
        self._out = self.ffi.new(f"{prefix}_out *")
        self._init = getattr(self.lib, f"{prefix}_init")
        self._step = getattr(self.lib, f"{prefix}_step")
        self.set_calibration(self.calibration)
        self.reset()

    def set_calibration(self, values: Mapping[str, float], validate: bool = True) -> None:
        """Write calibration values into the C struct (validated unless told otherwise).

        ``validate=False`` exists for tests of the C range check itself.
        """
        merged = {**self.calibration, **values}
        if validate:
            merged = self.spec.calibration(merged)
        for name, value in merged.items():
            setattr(self._calib, name, value)
        self.calibration = merged

    def reset(self) -> None:
        """Call ``<prefix>_init`` with the present calibration."""
        self._init(self._state, self._calib)

    def step(self, p_meas_bar: float, p_ref_bar: float) -> tuple[float, int]:
        """One sample: returns the command in mA and the status bits."""
        self._step(self._state, self._calib, p_meas_bar, p_ref_bar, self._out)
        return self._out.u, self._out.status

    def outputs(self) -> dict[str, float]:
        """All fields of the last output struct."""
        names = ("u", "status", *[s.name for s in self.spec.outputs])
        return {n: getattr(self._out, n) for n in names}

    @property
    def state(self) -> list[float]:
        """The state vector after the last call."""
        return list(self._state.x)

    def snapshot(self) -> bytes:
        """The whole state struct's bytes (the contract's part included), for :meth:`restore`."""
        return bytes(self.ffi.buffer(self._state))

    def restore(self, snapshot: bytes) -> None:
        """Put back a state struct taken by :meth:`snapshot`."""
        self.ffi.buffer(self._state)[:] = snapshot

    def set_state_entry(self, name: str, value: float) -> None:
        """Overwrite one entry of the state vector (a memory fault, in tests)."""
        self._state.x[[s.name for s in self.spec.state].index(name)] = value
