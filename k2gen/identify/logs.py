"""Logs of valve current and clutch pressure (docs/model-file.md §2): CSV and ASAM MDF4.

CSV is read with the standard library and numpy; MDF4 (``.mf4``, as INCA, CANape or asammdf
write it) through ``asammdf``. A bad log is refused with one :class:`K2GenError` that names
the column and the row (CSV: the line of the file; MDF4: the sample index), never repaired.
"""

from __future__ import annotations

import csv
import gc
import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from k2gen.actuator.model import LIMIT_RANGES
from k2gen.errors import K2GenError

#: the largest deviation of one sampling interval from the log's period, as a fraction
MAX_JITTER = 0.01
#: a log may pass a full scale (--u-max, --p-max) by this many deviations of its noise ...
NOISE_DEVIATIONS = 5.0
#: ... and by at least this fraction of the full scale (an ADC step on a noise-free log)
MIN_TOLERANCE = 1e-3
DEFAULT_NAMES = {"time": "t_s", "input": "u_ma", "output": "p_bar"}


@dataclass(frozen=True)
class ActuatorLog:
    """A uniformly sampled record of valve current and clutch pressure.

    Attributes
    ----------
    source : str
        File name, used in reports and errors.
    t_s : numpy.ndarray
        Time of each sample, s.
    u_ma : numpy.ndarray
        Valve current command, mA.
    p_bar : numpy.ndarray
        Measured clutch pressure, bar.
    ts_s : float
        Sampling period (the mean interval), s.

    """

    source: str
    t_s: np.ndarray
    u_ma: np.ndarray
    p_bar: np.ndarray
    ts_s: float

    def __len__(self) -> int:
        return len(self.t_s)


def _check_finite(source: str, name: str, values: np.ndarray, row_of) -> None:
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        raise K2GenError(f"{source}: {name} at {row_of(int(bad[0]))}", "a finite number",
                         float(values[bad[0]]))


def validate_log(source: str, t_s: np.ndarray, u_ma: np.ndarray, p_bar: np.ndarray,
                 names: Mapping[str, str], u_max_ma: float, row_of) -> ActuatorLog:
    """Check a log and return it; ``row_of(i)`` says where sample ``i`` is in the file.

    Raises
    ------
    K2GenError
        On NaN or Inf, a pressure beyond the model file's largest full scale, time that
        does not increase uniformly (jitter above 1 % of the period) or at a period outside
        the model file's range, fewer than 3 samples, or a current outside
        ``[0, u_max_ma]`` by more than its noise (``full_scale_tolerance``).

    """
    for key, values in (("time", t_s), ("input", u_ma), ("output", p_bar)):
        _check_finite(source, names[key], values, row_of)
    # beyond any valve a model file takes (LIMIT_RANGES): a misread cell, refused by its
    # row before the fit's sums overflow on it
    p_limit = LIMIT_RANGES["p_max_bar"][1]
    wild = np.flatnonzero(np.abs(p_bar) > p_limit)
    if wild.size:
        raise K2GenError(f"{source}: {names['output']} at {row_of(int(wild[0]))}",
                         f"|pressure| <= {p_limit:g} bar", float(p_bar[wild[0]]))
    if len(t_s) < 3:
        raise K2GenError(f"{source}: samples", "at least 3", len(t_s))
    dt = np.diff(t_s)
    back = np.flatnonzero(dt <= 0.0)
    if back.size:
        i = int(back[0]) + 1
        raise K2GenError(f"{source}: {names['time']} at {row_of(i)}",
                         "greater than the time before it", float(t_s[i]))
    ts_s = float((t_s[-1] - t_s[0]) / (len(t_s) - 1))
    ts_lo, ts_hi = LIMIT_RANGES["ts_s"]
    if not ts_lo < ts_s <= ts_hi:  # the model file's range: refused here, before the fit
        raise K2GenError(f"{source}: {names['time']}",
                         f"a sampling period {ts_lo:g} s < Ts <= {ts_hi:g} s", ts_s)
    off = np.flatnonzero(np.abs(dt - ts_s) > MAX_JITTER * ts_s)
    if off.size:
        i = int(off[0]) + 1
        raise K2GenError(f"{source}: {names['time']} at {row_of(i)}",
                         f"uniform sampling, interval {ts_s:.6g} s +- 1 %",
                         f"interval {float(dt[i - 1]):.6g} s")
    tol_ma = full_scale_tolerance(u_ma, u_max_ma)
    out = np.flatnonzero((u_ma < -tol_ma) | (u_ma > u_max_ma + tol_ma))
    if out.size:
        raise K2GenError(f"{source}: {names['input']} at {row_of(int(out[0]))}",
                         f"0 <= current <= u_max = {u_max_ma:g} mA, give or take the log's "
                         f"noise ({tol_ma:.2g} mA); a valve with a larger full scale: --u-max",
                         float(u_ma[out[0]]))
    # within the noise: clamped as the plant clamps its command (docs/model-file.md §1.2)
    return ActuatorLog(source, np.asarray(t_s, float),
                       np.clip(np.asarray(u_ma, float), 0.0, u_max_ma),
                       np.asarray(p_bar, float), ts_s)


def noise_sigma(values: np.ndarray) -> float:
    """The white noise on ``values``, estimated from their second differences.

    The second difference of white noise of deviation s has deviation sqrt(6) s; steps and
    ramps add to only a few of them, so their median absolute deviation (robust) ignores
    the signal.
    """
    d2 = np.diff(np.asarray(values, float), 2)
    if d2.size == 0:
        return 0.0
    mad = float(np.median(np.abs(d2 - np.median(d2))))
    return 1.4826 * mad / math.sqrt(6.0)


def full_scale_tolerance(values: np.ndarray, full_scale: float) -> float:
    """How far a log may pass a full scale by noise: 5 deviations, at least 0.1 % of it."""
    return max(NOISE_DEVIATIONS * noise_sigma(values), MIN_TOLERANCE * full_scale)


def _read_csv(path: Path, names: Mapping[str, str]) -> tuple[np.ndarray, ...]:
    try:
        # utf-8-sig: a spreadsheet's UTF-8 export starts with a byte-order mark
        with open(path, newline="", encoding="utf-8-sig") as fh:
            rows = list(csv.reader(fh))
    except UnicodeDecodeError as exc:
        raise K2GenError(path.name, "a UTF-8 text CSV (save it as UTF-8, not UTF-16 or "
                         "binary)", f"byte {exc.start}: {exc.object[exc.start:exc.start + 1]!r}"
                         ) from None
    except csv.Error as exc:
        raise K2GenError(path.name, "a CSV text file", str(exc)) from None
    if not rows:
        raise K2GenError(f"{path.name}: header", "a header row naming the columns", "empty file")
    header = [h.strip() for h in rows[0]]
    columns = []
    for key in ("time", "input", "output"):
        if names[key] not in header:
            raise K2GenError(f"{path.name}: --{key} column",
                             f"a column of the header {header[:12]}", names[key])
        columns.append(header.index(names[key]))
    data = np.empty((len(rows) - 1, 3))
    for i, row in enumerate(rows[1:]):
        for j, col in enumerate(columns):
            text = row[col].strip() if col < len(row) else ""
            try:
                data[i, j] = float(text)
            except ValueError:
                raise K2GenError(f"{path.name}: {header[col]} at line {i + 2}", "a number",
                                 text) from None
    return data[:, 0], data[:, 1], data[:, 2]


def _open_mdf(mdf_class, path: Path):
    """``mdf_class(path)``; a file it cannot open is one :class:`K2GenError`.

    asammdf raises many types for a file that is not MDF. A truncated one also leaves a
    half-built object whose ``__del__`` fails when it is collected ("Exception ignored in
    ..."): that second report is dropped, the error names the file once.
    """
    hook = sys.unraisablehook
    sys.unraisablehook = lambda _unraisable: None
    try:
        try:
            return mdf_class(str(path))
        except Exception as exc:
            failure = type(exc).__name__
        # the except clause has let go of the traceback: the half-built object goes now
        gc.collect()
    finally:
        sys.unraisablehook = hook
    raise K2GenError(path.name, "a readable ASAM MDF file", failure)


def _read_mdf(path: Path, names: Mapping[str, str]) -> tuple[np.ndarray, ...]:
    from asammdf import MDF  # heavy import, only when an MDF file is read

    with _open_mdf(MDF, path) as mdf:
        present = set(mdf.channels_db)

        def signal(name: str):
            option = next(f"--{k}" for k, v in names.items() if v == name)
            where = f"{path.name}: {option} channel"
            if name not in present:
                raise K2GenError(where, f"one of {sorted(present)[:12]}", name)
            if len(mdf.channels_db[name]) > 1:
                raise K2GenError(where, "a name that occurs in one group of the file",
                                 f"{name} in {len(mdf.channels_db[name])} groups")
            found = mdf.get(name)
            samples = np.asarray(found.samples)
            if samples.ndim != 1 or samples.dtype.kind not in "biuf":
                raise K2GenError(where, "numbers, one per sample",
                                 f"{name} of {samples.dtype} {samples.shape[1:] or ''}".strip())
            return found

        u, p = signal(names["input"]), signal(names["output"])
        # the time is a channel of that name, or else the master (time) channel of the input
        t = signal(names["time"]).samples if names["time"] in present else u.timestamps
        if len(p.samples) != len(u.samples) or not np.array_equal(p.timestamps, u.timestamps):
            raise K2GenError(f"{path.name}: channel {names['output']!r}",
                             f"sampled at the times of {names['input']!r}", None)
        return (np.asarray(t, float), np.asarray(u.samples, float),
                np.asarray(p.samples, float))


def read_log(path: str | Path, time: str = "t_s", input: str = "u_ma",  # noqa: A002
             output: str = "p_bar", u_max_ma: float = 1000.0) -> ActuatorLog:
    """Read a CSV or MDF4 log and validate it.

    Parameters
    ----------
    path : str or Path
        ``.csv`` (header row) or ``.mf4``/``.mdf``.
    time, input, output : str
        Column or channel names of time (s), valve current (mA) and pressure (bar).
    u_max_ma : float
        Full scale of the current: a sample outside ``[0, u_max_ma]`` is an error.

    Raises
    ------
    K2GenError
        Naming the file, the column or channel, and the row or sample.

    """
    path = Path(path)
    names = {"time": time, "input": input, "output": output}
    if not path.is_file():
        raise K2GenError("log", "an existing CSV or MDF4 file", str(path))
    suffix = path.suffix.lower()
    if suffix == ".csv":
        t, u, p = _read_csv(path, names)
        return validate_log(path.name, t, u, p, names, u_max_ma, lambda i: f"line {i + 2}")
    if suffix in (".mf4", ".mdf"):
        t, u, p = _read_mdf(path, names)
        return validate_log(path.name, t, u, p, names, u_max_ma, lambda i: f"sample {i}")
    raise K2GenError("log", "a .csv or .mf4 file", str(path))


def write_csv(path: str | Path, columns: Mapping[str, np.ndarray]) -> Path:
    """Write equally long columns as CSV with a header row (shortest exact floats)."""
    path = Path(path)
    names = list(columns)
    data = [np.asarray(columns[n]) for n in names]
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(names)
        for row in zip(*data, strict=True):
            writer.writerow([repr(float(v)) for v in row])
    return path


def write_mdf(path: str | Path, t_s: np.ndarray, channels: Mapping[str, np.ndarray],
              units: Mapping[str, str] | None = None, comment: str = "") -> Path:
    """Write channels sampled at ``t_s`` as one ASAM MDF 4.10 group (asammdf).

    The master channel is the time; every other channel keeps the name given, so a
    calibration tool finds it by that name.
    """
    from asammdf import MDF, Signal

    units = units or {}
    t = np.asarray(t_s, dtype=float)
    signals = [Signal(np.asarray(v), t, name=name, unit=units.get(name, ""))
               for name, v in channels.items()]
    mdf = MDF(version="4.10")
    mdf.append(signals, comment=comment or "k2gen")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mdf.save(str(path), overwrite=True)
    mdf.close()
    return path


def log_from_arrays(source: str, t_s: np.ndarray, u_ma: np.ndarray, p_bar: np.ndarray,
                    u_max_ma: float = 1000.0) -> ActuatorLog:
    """An :class:`ActuatorLog` from arrays, with the same checks as a file."""
    return validate_log(source, np.asarray(t_s, float), np.asarray(u_ma, float),
                        np.asarray(p_bar, float), DEFAULT_NAMES, u_max_ma,
                        lambda i: f"sample {i}")

