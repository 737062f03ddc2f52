"""B instances of one generated controller, stepped by one C call per sample.

The shared library is the generated ``<prefix>.c`` compiled together with
``c_harness/batch/batch_step.c``, which calls ``<prefix>_step`` on each instance in turn:
the same state structs and the same step function as on the ECU, each instance with its
own calibration. Inputs and outputs are numpy arrays, passed without copies.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from pathlib import Path

import cffi
import numpy as np

from k2gen.controllers import get_spec
from k2gen.controllers.spec import ControllerSpec
from k2gen.errors import K2GenError
from k2gen.native.build import (
    BUILD_DIR,
    GENERATED_DIR,
    build_dir_for,
    controller_sources,
)
from k2gen.native.plant import LOOP_C, LOOP_H, PLANT_C, PLANT_H, compile_shared, header_cdef
from k2gen.native.shipped import shipped_path

_NUMPY_REAL = {"double": np.float64, "float": np.float32}


def build_batch(prefix: str, generated_dir: Path = GENERATED_DIR,
                build_dir: Path = BUILD_DIR) -> Path:
    """``lib<prefix>_batch.so``: the controller, batch driver, C plant and chunk loop, -O2.

    The generated controller, ``batch_step.c``, the C plant and the closed loop of a chunk
    (``batch_loop.c``). Rebuilt only when a source is newer than the library.
    """
    sources = [*controller_sources(prefix, generated_dir),
               *(shipped_path(f"c_harness/batch/{name}")
                 for name in ("batch_step.c", Path(PLANT_C).name, Path(LOOP_C).name))]
    out = build_dir / "batch" / prefix / f"lib{prefix}_batch.so"
    defines = [f"-DBATCH_PREFIX={prefix}", f'-DBATCH_HEADER="{prefix}.h"',
               f"-I{generated_dir / prefix}"]
    return compile_shared(sources, out, defines)


def _library(prefix: str, generated_dir: Path) -> tuple[cffi.FFI, object]:
    """The declarations and the loaded library of ``prefix`` (built if out of date)."""
    path = build_batch(prefix, generated_dir, build_dir_for(generated_dir))
    return _load(prefix, generated_dir, path, path.stat().st_mtime_ns)


@functools.lru_cache(maxsize=16)
def _load(prefix: str, generated_dir: Path, path: Path, _mtime_ns: int
          ) -> tuple[cffi.FFI, object]:
    # once per process and library (a worker runs many chunks of one controller); a
    # rebuilt library has another mtime and is loaded again
    ffi = cffi.FFI()
    cdef = (generated_dir / prefix / f"{prefix}.cdef").read_text(encoding="utf-8")
    real = f"{prefix}_real"
    ffi.cdef(cdef + f"""
void {prefix}_batch_init(int n, {prefix}_state *states, const {prefix}_calib *calibs);
void {prefix}_batch_step(int n, {prefix}_state *states, const {prefix}_calib *calibs,
             const {real} *p_meas, const {real} *p_ref, {real} *u,
             uint32_t *status);
""" + header_cdef(PLANT_H) + header_cdef(LOOP_H) + f"""
void {prefix}_chunk(int n, const k2p_params *par, const {prefix}_calib *calibs,
            const k2l_run *run, int n_levels, const k2l_level *levels,
            const int64_t *ex_lo, const int64_t *ex_hi, double *queue,
            double *scratch, k2l_metrics *out, double *p_trace, double *u_trace);
""")
    lib = ffi.dlopen(str(path))
    return ffi, lib


class BatchController:
    """``n`` instances of ``prefix``, each with its own state and calibration.

    Parameters
    ----------
    prefix : str
        Controller prefix.
    calibrations : sequence of mapping, or int
        One calibration per instance (missing fields take the default), or a number of
        instances that all take the default.
    generated_dir : Path
        Where the generated folders are.
    spec : ControllerSpec, optional
        The spec the folder was generated from (the built-in one by default).

    """

    def __init__(self, prefix: str, calibrations: Sequence[Mapping[str, float]] | int,
                 generated_dir: Path = GENERATED_DIR, spec: ControllerSpec | None = None
                 ) -> None:
        self.prefix = prefix
        self.spec = spec or get_spec(prefix)
        if isinstance(calibrations, int):
            calibrations = [{}] * calibrations
        # a campaign passes one mapping for every instance: checked and packed once
        checked: dict[int, dict] = {}
        for c in calibrations:
            if id(c) not in checked:
                checked[id(c)] = self.spec.calibration(c)
        self.calibrations = [checked[id(c)] for c in calibrations]
        self.n = len(self.calibrations)
        self.ffi, self.lib = _library(prefix, generated_dir)
        self._states = self.ffi.new(f"{prefix}_state[]", self.n)
        self._calibs = self.ffi.new(f"{prefix}_calib[]", self.n)
        size = self.ffi.sizeof(f"{prefix}_calib")
        packed: dict[int, int] = {}  # calibration -> the first instance that holds it
        for i, cal in enumerate(self.calibrations):
            first = packed.setdefault(id(cal), i)
            if first != i:
                self.ffi.memmove(self._calibs + i, self._calibs + first, size)
                continue
            for name, value in cal.items():
                setattr(self._calibs[i], name, value)
        dtype = _NUMPY_REAL[self.spec.real]
        real = f"{prefix}_real"
        self._p_meas = np.zeros(self.n, dtype=dtype)
        self._p_ref = np.zeros(self.n, dtype=dtype)
        self.u = np.zeros(self.n, dtype=dtype)
        self.status = np.zeros(self.n, dtype=np.uint32)
        self._init = getattr(self.lib, f"{prefix}_batch_init")
        self._step = getattr(self.lib, f"{prefix}_batch_step")
        cast = self.ffi.cast
        self._ptrs = [cast(f"{real} *", self.ffi.from_buffer(a)) for a in
                      (self._p_meas, self._p_ref, self.u)]
        self._status_ptr = cast("uint32_t *", self.ffi.from_buffer(self.status))
        self.reset()

    def reset(self) -> None:
        """Every instance back to its initial state."""
        self._init(self.n, self._states, self._calibs)

    def step(self, p_meas_bar: np.ndarray, p_ref_bar: np.ndarray) -> tuple[np.ndarray,
                                                                          np.ndarray]:
        """One sample of every instance: the commands in mA and the status words.

        The returned arrays are the batch's own buffers, overwritten by the next step.
        """
        self._p_meas[:] = p_meas_bar
        self._p_ref[:] = p_ref_bar
        self._step(self.n, self._states, self._calibs, self._ptrs[0], self._ptrs[1],
                   self._ptrs[2], self._status_ptr)
        return self.u, self.status

    def state(self, i: int) -> list[float]:
        """The state vector of instance ``i``."""
        return list(self._states[i].x)

    def solver_work(self, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Instance ``i``'s solver arrays after its last step: QP, carry, both iterates.

        For a controller with an iterative solver (its state has them); float64 copies.

        Raises
        ------
        K2GenError
            For a controller without one.

        """
        if self.spec.solver is None:
            raise K2GenError("controller", "one with an iterative solver (its spec's solver)",
                             self.spec.prefix)
        s = self._states[i]
        qp = np.asarray(list(s.qp), dtype=float) if hasattr(s, "qp") else np.zeros(0)
        return (qp, np.asarray(list(s.carry), dtype=float),
                np.asarray([list(s.iterate[0]), list(s.iterate[1])], dtype=float))

    def states_array(self) -> np.ndarray:
        """Every instance's state vector, (n, nx), a view of the C structs (no copy)."""
        dtype = np.dtype(_NUMPY_REAL[self.spec.real])
        per_instance = self.ffi.sizeof(self._states[0]) // dtype.itemsize
        flat = np.frombuffer(self.ffi.buffer(self._states), dtype=dtype)
        return flat.reshape(self.n, per_instance)[:, :len(self.spec.state)]
