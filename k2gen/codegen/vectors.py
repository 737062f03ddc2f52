"""The integrator's recorded vectors: one controller's C, built on the host, over five groups.

The generated folder (``<prefix>.h``, ``.c``, ``_calib.c``, ``.cdef``, rendered in memory) is
written to a temporary directory, built with the integrator's flags and run through cffi:
the float64 build equals the CasADi reference bit for bit, and the float32 build is the
host's float32 C, the one a target's float32 build must equal. Every number recorded is
an integer bit pattern; the running hash covers every field of the output struct.

Groups (each starts from ``init`` with the default calibration):

1. steps of the reference, closed loop on a plant off its model (``VECTOR_PLANT``);
2. ramps up and down, closed loop;
3. a calibration change: a valid new value written while the step runs, with a step;
4. a torn write: a field NaN for a few samples during a hold, then restored;
5. IEEE specials: NaN (both signs), +-Inf, subnormals, -0, the largest finite number, as
   the measurement and as the reference.
"""

from __future__ import annotations

import hashlib
import math
import struct
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from k2gen.actuator.model import SINGLE_MODEL, HammersteinModel
from k2gen.actuator.plant import Perturbations, Plant
from k2gen.controllers.spec import ControllerSpec
from k2gen.errors import K2GenError
from k2gen.native.ffi import CController

#: FNV-1a, 32 bits: the running hash of the outputs, in the C self-test too
FNV_OFFSET = 2166136261
FNV_PRIME = 16777619
#: the calibration field the change and the torn write go to: the law's reference
#: trajectory where it has one (k2_mmpc's ten controllers share it; k2_cmpc's bound on it
#: first, since away from the valve model's fold the bound, not ``ref_pole``, sets it),
#: else the front end's bias gain, which every controller's model uses
CALIB_FIELD_PREFERENCE = ("ref_rate_max_per_s", "ref_pole", "bias_gain")
#: samples the torn field stays NaN
TORN_SAMPLES = 5
#: the closed-loop groups run on a plant off its model, with seeded sensor noise, so that
#: the estimators learn and every calibration field the step reads shapes the outputs
VECTOR_PLANT = Perturbations(noise_sigma_bar=0.05, time_constant_factor=0.8, gain_factor=1.3,
                             dead_zone_factor=1.1, seed=1)


@dataclass(frozen=True)
class CalibWrite:
    """A calibration tool's write: before the step of ``sample``, ``field`` becomes ``bits``."""

    sample: int
    field: str
    bits: int


@dataclass(frozen=True)
class Group:
    """One group of samples: its name and where it starts in the flat arrays."""

    name: str
    start: int
    stop: int


@dataclass(frozen=True)
class Recording:
    """Everything the vectors header prints, as integer bit patterns."""

    prefix: str
    real: str
    groups: list[Group]
    p_meas: list[int]
    p_ref: list[int]
    u: list[int]
    status: list[int]
    group_hash: list[int]
    writes: list[CalibWrite]


def _codec(real: str) -> tuple[Callable[[float], int], Callable[[int], float], int]:
    """(bits of a value, value of bits, bytes) of the controller's real type."""
    if real == "float":
        def bits32(v: float) -> int:
            with np.errstate(over="ignore"):
                return int(np.array([v], dtype=np.float32).view(np.uint32)[0])

        def value32(b: int) -> float:
            return float(np.array([b], dtype=np.uint32).view(np.float32)[0])
        return bits32, value32, 4
    return (lambda v: struct.unpack("<Q", struct.pack("<d", v))[0],
            lambda b: struct.unpack("<d", struct.pack("<Q", b))[0], 8)


def canonical_nan(real: str) -> int:
    """The bits every NaN output is hashed as: the sign and payload of a NaN are open."""
    return 0x7FC00000 if real == "float" else 0x7FF8000000000000


def hash_bits(h: int, bits: int, n_bytes: int) -> int:
    """FNV-1a over ``n_bytes`` of ``bits``, least significant byte first (any endianness).

    Examples
    --------
    >>> hex(hash_bits(FNV_OFFSET, 0x61, 1))   # FNV-1a of "a"
    '0xe40c292c'

    """
    for _ in range(n_bytes):
        h = ((h ^ (bits & 0xFF)) * FNV_PRIME) & 0xFFFFFFFF
        bits >>= 8
    return h


def calib_field(spec: ControllerSpec) -> str:
    """The field the change and the torn write go to."""
    for name in CALIB_FIELD_PREFERENCE:
        if name in spec.step_calib_names:
            return name
    raise K2GenError("calibration", f"a field among {', '.join(CALIB_FIELD_PREFERENCE)} for "
                     "the self-test's calibration groups", spec.step_calib_names)


def _specials(real: str, p_nominal: float) -> list[tuple[float, float]]:
    """(p_meas, p_ref) of the specials group: each special as measurement, then reference."""
    tiny = 1.4e-45 if real == "float" else 5e-324        # the smallest subnormal
    sub = 1e-40 if real == "float" else 1e-310           # a larger subnormal
    big = 3.4028234663852886e38 if real == "float" else 1.7976931348623157e308
    specials = [math.nan, -math.nan, math.inf, -math.inf, tiny, -tiny, sub, -sub, -0.0, big,
                -big]
    samples: list[tuple[float, float]] = [(p_nominal, p_nominal)] * 10
    for x in specials:
        samples += [(x, p_nominal)] * 3 + [(p_nominal, p_nominal)] * 2
        samples += [(p_nominal, x)] * 3 + [(p_nominal, p_nominal)] * 2
    samples += [(x, x) for x in specials]
    return samples + [(p_nominal, p_nominal)] * (100 - len(samples))


def _ramp(a: float, b: float, n: int) -> list[float]:
    return [a + (b - a) * k / n for k in range(n)]


class _Recorder:
    """Runs the built controller and appends every sample, in bit patterns."""

    def __init__(self, ctrl: CController, spec: ControllerSpec, model: HammersteinModel):
        self.ctrl, self.spec, self.model = ctrl, spec, model
        self.bits, self.value, self.n_bytes = _codec(spec.real)
        self.default = dict(ctrl.calibration)
        self.rec = Recording(spec.prefix, spec.real, [], [], [], [], [], [], [])
        self.names = [s.name for s in spec.outputs]

    def _as_real(self, v: float) -> float:
        return self.value(self.bits(v))

    def group(self, name: str, refs: list[float] | None = None,
              inputs: list[tuple[float, float]] | None = None,
              writes: dict[int, tuple[str, float]] | None = None) -> None:
        """Run one group from ``init``: closed loop on ``refs``, or open loop on ``inputs``."""
        rec, ctrl = self.rec, self.ctrl
        ctrl.set_calibration(self.default)
        ctrl.reset()
        plant = Plant(self.model, VECTOR_PLANT)
        start = len(rec.u)
        n = len(refs) if refs is not None else len(inputs or [])
        h = FNV_OFFSET
        for k in range(n):
            if writes and k in writes:
                field, value = writes[k]
                ctrl.set_calibration({field: value}, validate=False)
                rec.writes.append(CalibWrite(start + k, field, self.bits(value)))
            if refs is not None:
                p_meas, p_ref = plant.measure(), refs[k]
            else:
                p_meas, p_ref = inputs[k]  # type: ignore[index]
            p_meas, p_ref = self._as_real(p_meas), self._as_real(p_ref)
            u, status = ctrl.step(p_meas, p_ref)
            if refs is not None:
                plant.step(u)
            out = ctrl.outputs()
            rec.p_meas.append(self.bits(p_meas))
            rec.p_ref.append(self.bits(p_ref))
            rec.u.append(self.bits(u))
            rec.status.append(int(status))
            for field in ("u", "status", *self.names):
                v = out[field]
                if field == "status":
                    h = hash_bits(h, int(v), 4)
                else:
                    b = canonical_nan(self.spec.real) if math.isnan(v) else self.bits(v)
                    h = hash_bits(h, b, self.n_bytes)
        rec.groups.append(Group(name, start, len(rec.u)))
        rec.group_hash.append(h)


def record(spec: ControllerSpec, sources: dict[str, str],
           model: HammersteinModel = SINGLE_MODEL) -> Recording:
    """Build ``sources`` (file name -> text of the folder) on the host and record the groups."""
    key = hashlib.sha256(repr((spec.prefix, sorted(sources.items()), model.name,
                               repr(model.limits))).encode()).hexdigest()
    if key not in _CACHE:
        with tempfile.TemporaryDirectory(prefix="k2gen-vectors-") as tmp:
            folder = Path(tmp) / "generated" / spec.prefix
            folder.mkdir(parents=True)
            for name, text in sources.items():
                (folder / name).write_text(text, encoding="utf-8")
            ctrl = CController(spec.prefix, generated_dir=folder.parent, spec=spec)
            _CACHE[key] = _record(ctrl, spec, model)
    return _CACHE[key]


_CACHE: dict[str, Recording] = {}


def _record(ctrl: CController, spec: ControllerSpec, model: HammersteinModel) -> Recording:
    p_max = spec.limits.p_max_bar
    r = _Recorder(ctrl, spec, model)
    r.group("steps", refs=[0.0] * 20 + [0.25 * p_max] * 130 + [0.5 * p_max] * 150)
    r.group("ramps", refs=_ramp(0.0, 0.5 * p_max, 150) + _ramp(0.5 * p_max, 0.2 * p_max, 100))
    field = calib_field(spec)
    f = next(f for f in spec.calib if f.name == field)
    new_value = f.default + 0.5 * (f.hi - f.default)
    spec.calibration({field: new_value})  # a valid calibration: refused otherwise
    r.group("calibration change", refs=[0.25 * p_max] * 100 + [0.5 * p_max] * 100,
            writes={100: (field, new_value)})
    r.group("torn write", refs=[20.0 / 42.0 * p_max] * 150,
            writes={100: (field, math.nan), 100 + TORN_SAMPLES: (field, f.default)})
    r.group("IEEE specials", inputs=_specials(spec.real, 0.25 * p_max))
    return r.rec
