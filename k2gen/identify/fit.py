"""Identification of the model file's Hammerstein model from a log (simulation error).

The structure is docs/model-file.md §1: one transport delay and one current lag shared by all
regions, then in each pressure region a dead zone and a first-order linear part. The fit:

1. for every delay, a one-step least-squares (ARX) start per region, with the dead zone
   searched on a grid (the start only: on a slow, noisy valve the one-step pole is biased
   towards 1 and simulates badly);
2. a bounded nonlinear least squares (``scipy.optimize.least_squares``) of the *simulation*
   error over every continuous parameter: dead zones, poles, gains and the lag;
3. the delay that simulates best; with ``regions=N`` the region boundaries are chosen on a
   grid of pressure levels by the same simulation error, then refined locally.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from k2gen.actuator.model import GAIN_MAX_BAR_PER_MA, FirstOrderRegion, HammersteinModel, Limits
from k2gen.errors import K2GenError, RefusedFitError
from k2gen.identify.admissible import check_fit, check_log, region_count
from k2gen.identify.logs import ActuatorLog
from k2gen.identify.simulate import lag_pole_of, simulate_arrays

MAX_DELAY_SAMPLES = 10
MAX_LAG_S = 0.05
#: the lag's pole where the fit starts (about 1.4 samples): inside, so that it can go both ways
LAG_POLE_START = 0.5
#: pressure levels (fractions of the excited range) tried as region boundaries
BOUNDARY_GRID = 12
#: a region needs at least this many samples of the log in it to be fitted
MIN_REGION_SAMPLES = 50


@dataclass(frozen=True)
class IdentifySettings:
    """What to identify and how.

    Attributes
    ----------
    regions : int
        Number of pressure regions (boundaries chosen automatically), when ``bands`` is empty.
    bands : tuple of float
        Fixed region boundaries, bar, increasing (the thesis's 5.25, 21).
    max_delay_samples : int
        Largest transport delay searched, samples.
    u_max_ma, p_max_bar : float
        Full scales of current and pressure.
    name : str
        Name written into the model file.

    """

    regions: int = 1
    bands: tuple[float, ...] = ()
    max_delay_samples: int = MAX_DELAY_SAMPLES
    u_max_ma: float = 1000.0
    p_max_bar: float = 42.0
    name: str = "identified"

    def __post_init__(self) -> None:
        if not (isinstance(self.regions, int) and 1 <= self.regions <= 6):
            raise K2GenError("--regions", "an integer 1..6", self.regions)
        b = list(self.bands)
        if any(not math.isfinite(x) or not 0.0 < x < self.p_max_bar for x in b) or b != sorted(
                set(b)):
            raise K2GenError("--bands", f"increasing pressures in (0, p_max = "
                             f"{self.p_max_bar:g}) bar", ",".join(f"{x:g}" for x in b))
        if not 0 <= self.max_delay_samples <= 100:
            raise K2GenError("max_delay_samples", "0..100", self.max_delay_samples)

    @property
    def n_regions(self) -> int:
        """Regions of the fitted model."""
        return region_count(self.regions, self.bands)


@dataclass(frozen=True)
class _Fit:
    delay: int
    upper: np.ndarray          # boundaries, bar; last inf
    params: np.ndarray         # [u_dz..., pole..., gain..., lag_s]
    cost: float


def _unpack(params: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Dead zones, poles, gains and the lag's pole.

    The lag is fitted as its discrete pole: its time constant has no gradient at 0.
    """
    return params[:n], params[n:2 * n], params[2 * n:3 * n], float(params[3 * n])


def _simulated(log: ActuatorLog, delay: int, upper: np.ndarray, params: np.ndarray) -> np.ndarray:
    n = len(upper)
    dz, pole, gain, lag_pole = _unpack(params, n)
    return simulate_arrays(log.u_ma, log.p_bar[0], delay, lag_pole, upper, dz, pole, gain)


def _arx_start(log: ActuatorLog, delay: int, upper: np.ndarray,
               u_max_ma: float) -> np.ndarray:
    """One-step least squares per region, dead zone on a grid: the start of the fit."""
    n = len(upper)
    u_acting = np.concatenate([np.zeros(delay), log.u_ma[:len(log.u_ma) - delay]])[:-1]
    p_now, p_next = log.p_bar[:-1], log.p_bar[1:]
    region = np.searchsorted(upper, p_now, side="right")
    dz = np.full(n, 0.4 * u_max_ma)
    pole = np.full(n, 0.98)
    gain = np.full(n, 1e-3)
    dz_grid = np.linspace(0.0, 0.9 * u_max_ma, 91)
    for r in range(n):
        rows = region == r
        if rows.sum() < MIN_REGION_SAMPLES:
            continue
        # p_next = a p + b w for every dead zone on the grid at once: 2x2 normal equations
        x, y = p_now[rows], p_next[rows]
        w = np.maximum(u_acting[rows, None] - dz_grid[None, :], 0.0)
        s_xx, s_xy = x @ x, x @ y
        s_xw, s_ww, s_wy = x @ w, np.sum(w * w, axis=0), y @ w
        det = s_xx * s_ww - s_xw ** 2
        ok = det > 1e-12 * s_xx * np.maximum(s_ww, 1e-300)
        with np.errstate(divide="ignore", invalid="ignore"):
            a = (s_xy * s_ww - s_xw * s_wy) / det
            b = (s_xx * s_wy - s_xw * s_xy) / det
            res = y @ y - 2 * a * s_xy - 2 * b * s_wy + a * a * s_xx + 2 * a * b * s_xw \
                + b * b * s_ww
        ok &= (a > 0.0) & (a < 1.0) & (b > 0.0)
        if np.any(ok):
            j = int(np.argmin(np.where(ok, res, np.inf)))
            dz[r], pole[r], gain[r] = dz_grid[j], a[j], b[j]
    return np.concatenate([dz, pole, gain, [LAG_POLE_START]])


def _refine(log: ActuatorLog, delay: int, upper: np.ndarray, start: np.ndarray,
            u_max_ma: float, max_nfev: int | None = None) -> _Fit:
    n = len(upper)
    lo = np.concatenate([np.zeros(n), np.full(n, 1e-3), np.full(n, 1e-9), [0.0]])
    hi = np.concatenate([np.full(n, u_max_ma * 0.999), np.full(n, 1.0 - 1e-7),
                         np.full(n, 10.0), [lag_pole_of(MAX_LAG_S, log.ts_s)]])
    x0 = np.clip(start, lo, hi)

    def residual(params: np.ndarray) -> np.ndarray:
        return _simulated(log, delay, upper, params) - log.p_bar

    # lsmr: the Jacobian is tall (one row a sample) and an SVD of it each iteration costs
    # more than the simulations do
    sol = least_squares(residual, x0, bounds=(lo, hi), x_scale="jac", max_nfev=max_nfev,
                        diff_step=1e-6, tr_solver="lsmr")
    return _Fit(delay, upper, sol.x, float(np.sum(sol.fun ** 2)))


def _fit_bands(log: ActuatorLog, upper: np.ndarray, settings: IdentifySettings,
               delays: Sequence[int], max_nfev: int | None = None) -> _Fit:
    best: _Fit | None = None
    for d in delays:
        fit = _refine(log, d, upper, _arx_start(log, d, upper, settings.u_max_ma),
                      settings.u_max_ma, max_nfev)
        if best is None or fit.cost < best.cost:
            best = fit
    assert best is not None
    return best


def _candidate_boundaries(log: ActuatorLog) -> np.ndarray:
    lo, hi = np.percentile(log.p_bar, [5.0, 95.0])
    return np.linspace(lo, hi, BOUNDARY_GRID + 2)[1:-1]


def _enough_in_each(log: ActuatorLog, upper: np.ndarray) -> bool:
    counts = np.bincount(np.searchsorted(upper, log.p_bar, side="right"), minlength=len(upper))
    return bool(np.all(counts >= MIN_REGION_SAMPLES))


def _choose_boundaries(log: ActuatorLog, settings: IdentifySettings, delay: int) -> _Fit:
    """Boundaries by simulation error: a grid of pressure levels, then a finer local look."""
    grid = _candidate_boundaries(log)
    best: _Fit | None = None
    for combo in itertools.combinations(grid, settings.regions - 1):
        upper = np.array([*combo, math.inf])
        if not _enough_in_each(log, upper):
            continue
        fit = _fit_bands(log, upper, settings, [delay], max_nfev=40)
        if best is None or fit.cost < best.cost:
            best = fit
    if best is None:
        raise K2GenError("--regions", f"at most as many regions as the log's pressure range "
                         f"supports ({MIN_REGION_SAMPLES} samples each)", settings.regions)
    return best


def _local_boundaries(log: ActuatorLog, settings: IdentifySettings, best: _Fit) -> _Fit:
    """Each boundary moved by up to half a grid step, kept where it simulates better."""
    grid = _candidate_boundaries(log)
    step = grid[1] - grid[0]
    delay = best.delay
    for j in range(settings.regions - 1):
        for offset in np.linspace(-0.5, 0.5, 5) * step:
            upper = best.upper.copy()
            upper[j] += offset
            if not (np.all(np.diff(upper[:-1]) > 0) and _enough_in_each(log, upper)):
                continue
            fit = _refine(log, delay, upper, best.params, settings.u_max_ma, max_nfev=40)
            if fit.cost < best.cost:
                best = fit
    return best


def _model_of(fit: _Fit, log: ActuatorLog, settings: IdentifySettings) -> HammersteinModel:
    n = len(fit.upper)
    dz, pole, gain, lag_pole = _unpack(fit.params, n)
    for r in range(n):  # the fit searches further than a model file takes
        if gain[r] > GAIN_MAX_BAR_PER_MA:
            raise RefusedFitError(
                f"region[{r}] gain, bar/mA", f"at most {GAIN_MAX_BAR_PER_MA:g} per sample, "
                "the controllers' range: is the current logged in mA (--input)?",
                float(f"{gain[r]:.4g}"))
    lag_s = -log.ts_s / math.log(lag_pole) if lag_pole > 0.0 else 0.0
    regions = tuple(FirstOrderRegion(float(dz[r]), float(pole[r]), float(gain[r]),
                                     p_upper_bar=float(fit.upper[r])) for r in range(n))
    limits = Limits(settings.u_max_ma, settings.p_max_bar, log.ts_s)
    # a lag shorter than a tenth of a sample is no lag that the samples can show
    lag = float(lag_s) if lag_s > 0.1 * log.ts_s else 0.0
    return HammersteinModel(settings.name, regions, limits, delay_samples=fit.delay, lag_s=lag)


def check_excitation(log: ActuatorLog, settings: IdentifySettings) -> None:
    """Refuse a log that cannot identify the model (``k2gen.identify.admissible.check_log``)."""
    check_log(log, settings.n_regions, settings.u_max_ma, settings.p_max_bar)


def identify(log: ActuatorLog, settings: IdentifySettings | None = None) -> HammersteinModel:
    """Fit the model file's model to ``log`` by simulation error.

    Parameters
    ----------
    log : ActuatorLog
        Open-loop (or closed-loop) record of current and pressure.
    settings : IdentifySettings
        Regions or fixed bands, delay range, full scales.

    Returns
    -------
    HammersteinModel
        With ``limits.ts_s`` the period of the log.

    Raises
    ------
    K2GenError
        When the log cannot identify the model (``k2gen.identify.admissible.check_log``).
    RefusedFitError
        When the fitted model's time constants are too long for the log to show, or a
        region's gain beyond what a model file takes.

    """
    settings = settings or IdentifySettings()
    check_excitation(log, settings)
    delays = range(settings.max_delay_samples + 1)
    single = np.array([math.inf])
    if settings.bands:
        fit = _fit_bands(log, np.array([*settings.bands, math.inf]), settings, delays)
    else:
        fit = _fit_bands(log, single, settings, delays)
        if settings.regions > 1:
            # the delay is a property of the line, not of the region: found on one region
            # boundaries at the one-region delay, then the delay again with those regions
            # (one region is the wrong model and may trade delay for lag), then boundaries
            fit = _choose_boundaries(log, settings, fit.delay)
            fit = _fit_bands(log, fit.upper, settings, delays)
            fit = _local_boundaries(log, settings, fit)
    model = _model_of(fit, log, settings)
    check_fit(model, log)
    return model
