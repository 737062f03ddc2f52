"""The C batch plant (``c_harness/batch/batch_plant.c``): B plants per call, or in a chunk.

:class:`CBatchPlant` steps the C plant from Python, one call per sample, with the methods of
:class:`k2gen.actuator.batch_plant.BatchPlant` (the reference a test holds it to). Its
constants come from a numpy plant (:meth:`BatchPlant.constants`), so both start from the
same bits; its noise is the counter-based stream of :mod:`k2gen.actuator.noise`.
:func:`fill_params` packs the same constants for the closed loop of
:mod:`k2gen.native.batch`.
"""

from __future__ import annotations

import os
import re
import subprocess
from collections.abc import Sequence
from pathlib import Path

import cffi
import numpy as np

from k2gen.actuator.batch_plant import BatchPlant
from k2gen.actuator.model import HammersteinModel
from k2gen.actuator.plant import Perturbations
from k2gen.errors import K2GenError
from k2gen.native.build import BUILD_DIR, COMMON_FLAGS, SHARED_FLAGS, WARNING_FLAGS, compiler
from k2gen.native.shipped import shipped_path

PLANT_C = "c_harness/batch/batch_plant.c"
PLANT_H = "c_harness/batch/batch_plant.h"
LOOP_C = "c_harness/batch/batch_loop.c"
LOOP_H = "c_harness/batch/batch_loop.h"


def header_cdef(relative: str) -> str:
    """A header of ``c_harness/batch`` as cffi declarations (its integer macros substituted)."""
    text = shipped_path(relative).read_text(encoding="utf-8")
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    macros = dict(re.findall(r"^#define (K2[PL]_\w+) (\d+)\s*$", text, flags=re.M))
    body = "\n".join(line for line in text.splitlines() if not line.startswith("#"))
    for name, value in macros.items():
        body = re.sub(rf"\b{name}\b", value, body)
    return body


def max_regions() -> int:
    """K2P_MAX_REGIONS of the C plant."""
    text = shipped_path(PLANT_H).read_text(encoding="utf-8")
    return int(re.search(r"#define K2P_MAX_REGIONS (\d+)", text).group(1))


def compile_shared(sources: Sequence[Path], out: Path, defines: Sequence[str] = ()) -> Path:
    """``out`` built -O2 from ``sources`` (and the headers beside them), when one is newer."""
    deps = [*sources, *(p for s in sources for p in s.parent.glob("*.h"))]
    if out.exists() and all(out.stat().st_mtime >= s.stat().st_mtime for s in deps):
        return out
    out.parent.mkdir(parents=True, exist_ok=True)
    # workers of a cluster may build the same library at once: each builds its own file and
    # renames it into place, so a library that exists is always complete
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    cmd = [compiler(), *COMMON_FLAGS, *WARNING_FLAGS, *SHARED_FLAGS, *defines,
           *map(str, sources), "-o", str(tmp), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    os.replace(tmp, out)
    return out


#: numpy's type of each C scalar type of the batch structs
NUMPY_OF_C = {"double": np.float64, "int": np.int32, "int64_t": np.int64,
              "uint32_t": np.uint32, "uint64_t": np.uint64}


def struct_dtype(ffi: cffi.FFI, cname: str) -> np.dtype:
    """The numpy view of the C struct ``cname``: its fields at their C offsets.

    Fixed-size arrays become numpy subarrays, so a numpy record array and the C array of
    structs share one layout and are copied into each other whole.
    """
    ctype = ffi.typeof(cname)
    names, formats, offsets = [], [], []
    for name, field in ctype.fields:
        names.append(name)
        if field.type.kind == "array":
            formats.append((NUMPY_OF_C[field.type.item.cname], (field.type.length,)))
        else:
            formats.append(NUMPY_OF_C[field.type.cname])
        offsets.append(field.offset)
    return np.dtype({"names": names, "formats": formats, "offsets": offsets,
                     "itemsize": ffi.sizeof(ctype)})


def fill_params(ffi: cffi.FFI, plant: BatchPlant):
    """A ``k2p_params[]`` of the numpy plant's instances (its own constants, bit for bit)."""
    if plant.sensor_at != "clutch":  # the C plant measures where §8's chain does only
        raise K2GenError("sensor_at", "'clutch' (the C plant measures there)", plant.sensor_at)
    c = plant.constants()
    n_reg = c["upper"].shape[1]
    if n_reg > max_regions():
        raise K2GenError("regions", f"at most {max_regions()} per model (the C plant)", n_reg)
    rec = np.zeros(plant.n, dtype=struct_dtype(ffi, "k2p_params"))
    rec["n_regions"] = n_reg
    rec["ts_s"], rec["u_max_ma"] = plant.ts_s, plant.u_max_ma
    for name in ("upper", "pole", "gain", "dz", "dump_pole", "tau0", "steady0", "dz0"):
        rec[name][:, :n_reg] = c[name]
    for name in ("model_lag_pole", "lag_pole", "half_band_ma", "tcf", "gf", "dzf",
                 "drift_tau", "drift_gain", "blend_bar", "sigma_bar", "quant_bar", "fill_ma_s",
                 "dump_ratio", "dp_max_bar", "filter_pole", "leak_keep", "line_a", "line_b"):
        rec[name] = c[name]
    for name in ("drifting", "flow_on", "line_on"):
        rec[name] = np.asarray(c[name], dtype=bool)
    for name in ("delay", "leak_k", "seed"):
        rec[name] = c[name]
    params = ffi.new("k2p_params[]", plant.n)
    ffi.memmove(params, rec, rec.nbytes)
    return params


def build_plant(build_dir: Path = BUILD_DIR) -> Path:
    """``libk2plant.so``: the C batch plant alone (the open-loop twin of the numpy plant)."""
    return compile_shared([shipped_path(PLANT_C)], build_dir / "batch" / "libk2plant.so")


class CBatchPlant:
    """The C plant of ``plants``, stepped from Python: ``measure()``, ``step(u)``, ``p_bar``.

    Parameters
    ----------
    plants : sequence of (HammersteinModel, Perturbations)
        As :class:`BatchPlant`'s.

    """

    def __init__(self, plants: Sequence[tuple[HammersteinModel, Perturbations]]) -> None:
        reference = BatchPlant(plants, noise="counter")
        self.n, self.ts_s, self.u_max_ma = reference.n, reference.ts_s, reference.u_max_ma
        self.ffi = cffi.FFI()
        self.ffi.cdef(header_cdef(PLANT_H))
        self.lib = self.ffi.dlopen(str(build_plant()))
        self._params = fill_params(self.ffi, reference)
        self._states = self.ffi.new("k2p_state[]", self.n)
        self._queue = self.ffi.new("double[]", int(np.sum(reference.constants()["delay"] + 1)))
        self._meas = np.zeros(self.n)
        self._u = np.zeros(self.n)
        self.reset()

    def reset(self) -> None:
        """Every instance at 0 bar, its noise stream restarted."""
        self.lib.k2p_batch_reset(self.n, self._params, self._states, self._queue)

    def measure(self) -> np.ndarray:
        """The sensor readings, bar (a new array)."""
        ptr = self.ffi.cast("double *", self.ffi.from_buffer(self._meas))
        self.lib.k2p_batch_measure(self.n, self._params, self._states, ptr)
        return self._meas.copy()

    def step(self, u_ma: np.ndarray) -> None:
        """Apply the commands for one sampling period."""
        self._u[:] = u_ma
        ptr = self.ffi.cast("double *", self.ffi.from_buffer(self._u))
        self.lib.k2p_batch_step(self.n, self._params, self._states, ptr)

    @property
    def p_bar(self) -> np.ndarray:
        """The clutch pressures, bar."""
        return np.array([self._states[i].p_bar for i in range(self.n)])

    def normals(self, seed: int, first: int, count: int) -> np.ndarray:
        """Draws ``first ...`` of the stream ``seed``, from the C generator."""
        out = np.zeros(count)
        self.lib.k2p_normals(seed, first, count,
                             self.ffi.cast("double *", self.ffi.from_buffer(out)))
        return out
