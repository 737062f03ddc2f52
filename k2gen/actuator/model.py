"""Units, limits and the Hammerstein models of the K2 actuator (docs/requirements.md §1-2).

A model is what the model file of docs/model-file.md §1 holds; :func:`model_from_mapping` turns
the parsed TOML into one and names the first bad field. The thesis's two models ship as model
files beside this module and are read from them.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from k2gen.actuator.hydraulics import MODEL_FILE_KEYS, check_hydraulic
from k2gen.errors import K2GenError

BUILTIN_DIR = Path(__file__).resolve().parent / "models"
#: the longest transport delay a model file may state, samples
MAX_DELAY_SAMPLES = 100


#: the ranges a valve's limits may take (exclusive below, inclusive above): wide enough for
#: any solenoid driver, clutch and ECU task, narrow enough that every default derived from
#: them (a slew bound per sample, a ramp per second, a lag's pole) stays a finite number
LIMIT_RANGES = {"u_max_ma": (0.0, 1e5), "p_max_bar": (0.0, 1e4), "ts_s": (1e-6, 1.0)}


#: the largest gain of a region, bar/mA per sample: the end of the controllers' calibration
#: range of it (identify's fit searches up to 10 and a fit beyond this is refused)
GAIN_MAX_BAR_PER_MA = 1.0


@dataclass(frozen=True)
class Limits:
    """Physical range of the actuator and the controller's sampling period.

    Attributes
    ----------
    u_max_ma : float
        Largest valve current, mA.
    p_max_bar : float
        Largest clutch pressure, bar.
    ts_s : float
        Sampling period of the controller task, s.

    """

    u_max_ma: float = 1000.0
    p_max_bar: float = 42.0
    ts_s: float = 1e-3

    def __post_init__(self) -> None:
        for name, (lo, hi) in LIMIT_RANGES.items():
            value = getattr(self, name)
            if not lo < value <= hi:
                raise K2GenError(name, f"{lo:g} < {name} <= {hi:g}", value)


@dataclass(frozen=True)
class FirstOrderRegion:
    """One Hammerstein model: dead zone, then ``p(k+1) = pole*p(k) + gain*w(k)``.

    The thesis writes ``G(z) = beta / (z + alpha)``; here ``pole = -alpha`` and
    ``gain = beta`` so that every number is positive.

    Attributes
    ----------
    u_dz_ma : float
        Dead zone of the valve, mA: ``w = max(0, u - u_dz_ma)``.
    pole : float
        Discrete pole of the linear part at ``Ts``, strictly inside (0, 1).
    gain_bar_per_ma : float
        Input gain of the linear part, bar per mA per sample.
    p_upper_bar : float
        The region holds for ``p < p_upper_bar`` (``inf`` for the last one).

    """

    u_dz_ma: float
    pole: float
    gain_bar_per_ma: float
    p_upper_bar: float = math.inf

    def __post_init__(self) -> None:
        if not 0.0 < self.pole < 1.0:
            raise K2GenError("pole", "0 < pole < 1", self.pole)
        if not 0.0 < self.gain_bar_per_ma <= GAIN_MAX_BAR_PER_MA:
            raise K2GenError("gain_bar_per_ma", f"0 < gain_bar_per_ma <= {GAIN_MAX_BAR_PER_MA:g}",
                             self.gain_bar_per_ma)
        if not self.u_dz_ma >= 0.0:
            raise K2GenError("u_dz_ma", ">= 0", self.u_dz_ma)

    def steady_pressure_bar(self, u_ma: float) -> float:
        """Steady pressure for a constant current, bar."""
        return self.gain_bar_per_ma * max(0.0, u_ma - self.u_dz_ma) / (1.0 - self.pole)


@dataclass(frozen=True)
class HammersteinModel:
    """Piecewise Hammerstein model: the region is chosen by the current pressure.

    Attributes
    ----------
    name : str
        Short name used in reports (``"single"``, ``"three-region"``).
    regions : tuple of FirstOrderRegion
        Ordered by ``p_upper_bar``; the last has ``p_upper_bar = inf``.
    limits : Limits
        Actuator range and sampling period the poles were identified at.
    delay_samples : int
        Transport delay before the current lag, whole samples.
    lag_s : float
        Time constant of the first-order current lag, s (0: none).
    hydraulics : tuple of (str, float)
        The clutch's own hydraulics the model file states (its optional ``[hydraulics]``
        table, docs/requirements.md §8), sorted by name: what the SIL and the campaign simulate
        on top of the Hammerstein model. The controllers are built from the regions alone.

    """

    name: str
    regions: tuple[FirstOrderRegion, ...]
    limits: Limits = Limits()
    delay_samples: int = 0
    lag_s: float = 0.0
    hydraulics: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        if not self.regions or not math.isinf(self.regions[-1].p_upper_bar):
            raise K2GenError("regions", "non-empty, last region unbounded above", self.regions)
        uppers = [r.p_upper_bar for r in self.regions]
        if uppers != sorted(uppers) or len(set(uppers)) != len(uppers):
            raise K2GenError("regions", "ordered by p_upper_bar, strictly increasing", uppers)
        if not (isinstance(self.delay_samples, int) and not isinstance(self.delay_samples, bool)
                and 0 <= self.delay_samples <= MAX_DELAY_SAMPLES):
            raise K2GenError("delay_samples", f"an integer 0..{MAX_DELAY_SAMPLES}",
                             self.delay_samples)
        if not (math.isfinite(self.lag_s) and 0.0 <= self.lag_s <= 1.0):
            raise K2GenError("lag_s", "0 <= lag_s <= 1 s", self.lag_s)
        for key, value in self.hydraulics:
            if key not in MODEL_FILE_KEYS:
                raise K2GenError(f"hydraulics.{key}", f"one of {list(MODEL_FILE_KEYS)}", value)
            try:
                check_hydraulic(key, value)
            except K2GenError as exc:
                raise K2GenError(f"hydraulics.{key}", exc.allowed, exc.got) from None
        for k, reg in enumerate(self.regions):
            if reg.u_dz_ma >= self.limits.u_max_ma:
                raise K2GenError(f"region[{k}].u_dz_ma", f"0 <= u_dz_ma < u_max_ma = "
                                 f"{self.limits.u_max_ma}", reg.u_dz_ma)

    @property
    def lag_pole(self) -> float:
        """``exp(-ts_s / lag_s)``, the discrete pole of the current lag (0 when none)."""
        return math.exp(-self.limits.ts_s / self.lag_s) if self.lag_s else 0.0

    def region(self, p_bar: float) -> FirstOrderRegion:
        """The region that holds at pressure ``p_bar``."""
        for reg in self.regions:
            if p_bar < reg.p_upper_bar:
                return reg
        return self.regions[-1]


#: a model's name goes into file and folder names, C comments, the A2L and Markdown: it
#: is held to these characters (docs/model-file.md §1)
MODEL_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9 _.+-]{0,63}")
MODEL_NAME_ALLOWED = ("1 to 64 of the characters A-Z a-z 0-9 space _ . + -, starting with a "
                      "letter or digit")

_TOP_KEYS = {"name": str, "ts_s": float, "u_max_ma": float, "p_max_bar": float,
             "delay_samples": int, "lag_s": float}
_REGION_KEYS = ("p_upper_bar", "u_dz_ma", "pole", "gain_bar_per_ma")


def _number(doc: Mapping[str, Any], key: str, where: str, kind: type = float) -> Any:
    value = doc.get(key)
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise K2GenError(f"{where}{key}", "an integer", value)
        return value
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise K2GenError(f"{where}{key}", "a number", value)
    return float(value)


def _region_from_mapping(k: int, doc: Any, last: bool) -> FirstOrderRegion:
    where = f"region[{k}]."
    if not isinstance(doc, Mapping):
        raise K2GenError(f"region[{k}]", "a table", doc)
    unknown = sorted(set(doc) - set(_REGION_KEYS))
    if unknown:
        raise K2GenError(f"{where}{unknown[0]}", f"one of {list(_REGION_KEYS)}", doc[unknown[0]])
    if last and "p_upper_bar" in doc:
        raise K2GenError(f"{where}p_upper_bar", "absent on the last region (unbounded)",
                         doc["p_upper_bar"])
    if not last and "p_upper_bar" not in doc:
        raise K2GenError(f"{where}p_upper_bar", "given on every region but the last", None)
    values = {key: _number(doc, key, where) for key in _REGION_KEYS[1:]}
    upper = math.inf if last else _number(doc, "p_upper_bar", where)
    try:
        return FirstOrderRegion(p_upper_bar=upper, **values)
    except K2GenError as exc:
        raise exc.within(where) from None


def model_from_mapping(doc: Mapping[str, Any], source: str = "model") -> HammersteinModel:
    """The model that a parsed model file (docs/model-file.md §1) describes.

    Parameters
    ----------
    doc : mapping
        The TOML document as ``tomllib`` returns it.
    source : str
        Where it came from, put in front of the field of an error.

    Raises
    ------
    K2GenError
        Naming the first bad field (``"my_valve.toml: region[1].pole"``) and its range.

    Examples
    --------
    >>> m = model_from_mapping({"name": "x", "ts_s": 0.002, "u_max_ma": 1200.0,
    ...     "p_max_bar": 30.0, "delay_samples": 1, "lag_s": 0.003,
    ...     "region": [{"u_dz_ma": 300.0, "pole": 0.95, "gain_bar_per_ma": 0.002}]})
    >>> m.limits.ts_s, m.delay_samples, m.regions[0].pole
    (0.002, 1, 0.95)

    """
    try:
        if not isinstance(doc, Mapping):
            raise K2GenError("document", "a TOML table", doc)
        allowed = set(_TOP_KEYS) | {"region", "fit", "hydraulics"}
        unknown = sorted(set(doc) - allowed)
        if unknown:
            raise K2GenError(unknown[0], f"one of {sorted(allowed)}", doc[unknown[0]])
        name = doc.get("name")
        if not isinstance(name, str) or not MODEL_NAME.fullmatch(name.strip()):
            raise K2GenError("name", MODEL_NAME_ALLOWED, name if not isinstance(name, str)
                             else name[:80])
        limits = Limits(**{k: _number(doc, k, "") for k in ("u_max_ma", "p_max_bar", "ts_s")})
        regions_doc = doc.get("region")
        if not isinstance(regions_doc, list) or not regions_doc:
            raise K2GenError("region", "one or more [[region]] tables", regions_doc)
        regions = tuple(_region_from_mapping(k, r, k == len(regions_doc) - 1)
                        for k, r in enumerate(regions_doc))
        fit = doc.get("fit", {})
        if not isinstance(fit, Mapping):
            raise K2GenError("fit", "a table of numbers", fit)
        for key, value in fit.items():  # identify's figures, read back by the reports
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise K2GenError(f"fit.{key}", "a number", value)
        hyd = doc.get("hydraulics", {})
        if not isinstance(hyd, Mapping):
            raise K2GenError("hydraulics", f"a table of {list(MODEL_FILE_KEYS)}", hyd)
        return HammersteinModel(name.strip(), regions, limits,
                                delay_samples=_number(doc, "delay_samples", "", int),
                                lag_s=_number(doc, "lag_s", ""),
                                hydraulics=tuple(sorted(hyd.items())))
    except K2GenError as exc:
        raise exc.within(f"{source}: ") from None


def read_model_file(path: str | Path) -> HammersteinModel:
    """Read and validate a model file (TOML, docs/model-file.md §1).

    Raises
    ------
    K2GenError
        When the file cannot be read, is not TOML, or a field is out of range.

    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise K2GenError("model file", "a readable UTF-8 TOML file", str(path)) from exc
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise K2GenError(f"{path.name}", f"valid TOML ({exc})", str(path)) from None
    return model_from_mapping(doc, path.name)


LIMITS = Limits()

#: Single model of docs/requirements.md §2 (thesis section 3.1.1), read from ``models/single.toml``.
SINGLE_MODEL = read_model_file(BUILTIN_DIR / "single.toml")

#: Three-region model of docs/requirements.md §2 (thesis section 3.2.1); regions by pressure.
THREE_REGION_MODEL = read_model_file(BUILTIN_DIR / "three-region.toml")

MODELS = {m.name: m for m in (SINGLE_MODEL, THREE_REGION_MODEL)}


def time_optimal_rise_s(model: HammersteinModel, p_target_bar: float) -> float:
    """10-90 % rise time with the current held at ``U_max`` from ``p = 0``, s.

    This is the physical limit: no controller rises faster on that plant. The model's own
    delay and current lag are included.

    Examples
    --------
    >>> round(time_optimal_rise_s(SINGLE_MODEL, 0.25 * 42.0) * 1e3)
    37

    """
    lim = model.limits
    p, k, k10, i_ma = 0.0, 0, None, 0.0
    while p < 0.9 * p_target_bar:
        if k10 is None and p >= 0.1 * p_target_bar:
            k10 = k
        u = lim.u_max_ma if k >= model.delay_samples else 0.0
        i_ma = model.lag_pole * i_ma + (1.0 - model.lag_pole) * u
        reg = model.region(p)
        p = reg.pole * p + reg.gain_bar_per_ma * max(0.0, i_ma - reg.u_dz_ma)
        k += 1
        if k > 10_000_000:
            raise K2GenError("p_target_bar", "reachable at U_max", p_target_bar)
    if k10 is None:
        k10 = k
    return (k - k10) * lim.ts_s
