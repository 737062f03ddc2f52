"""Units, limits and the Hammerstein models of the K2 actuator (SPEC.md sections 1-2)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from k2gen.errors import K2GenError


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
        for name in ("u_max_ma", "p_max_bar", "ts_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise K2GenError(name, "a finite number > 0", value)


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
        if not self.gain_bar_per_ma > 0.0:
            raise K2GenError("gain_bar_per_ma", "> 0", self.gain_bar_per_ma)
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

    """

    name: str
    regions: tuple[FirstOrderRegion, ...]
    limits: Limits = Limits()

    def __post_init__(self) -> None:
        if not self.regions or not math.isinf(self.regions[-1].p_upper_bar):
            raise K2GenError("regions", "non-empty, last region unbounded above", self.regions)
        uppers = [r.p_upper_bar for r in self.regions]
        if uppers != sorted(uppers):
            raise K2GenError("regions", "ordered by p_upper_bar", uppers)

    def region(self, p_bar: float) -> FirstOrderRegion:
        """The region that holds at pressure ``p_bar``."""
        for reg in self.regions:
            if p_bar < reg.p_upper_bar:
                return reg
        return self.regions[-1]


LIMITS = Limits()

#: Single model of SPEC.md section 2 (thesis section 3.1.1).
SINGLE_MODEL = HammersteinModel(
    "single", (FirstOrderRegion(u_dz_ma=389.9676, pole=0.9939, gain_bar_per_ma=4.1746e-4),)
)

#: Three-region model of SPEC.md section 2 (thesis section 3.2.1); regions by pressure.
THREE_REGION_MODEL = HammersteinModel(
    "three-region",
    (
        FirstOrderRegion(337.0901, 0.9717, 0.001225, p_upper_bar=0.125 * LIMITS.p_max_bar),
        FirstOrderRegion(367.69, 0.9711, 0.001635, p_upper_bar=0.5 * LIMITS.p_max_bar),
        FirstOrderRegion(421.179, 0.9513, 0.003533),
    ),
)

MODELS = {m.name: m for m in (SINGLE_MODEL, THREE_REGION_MODEL)}


def time_optimal_rise_s(model: HammersteinModel, p_target_bar: float) -> float:
    """10-90 % rise time with the current held at ``U_max`` from ``p = 0``, s.

    This is the physical limit: no controller rises faster on that plant.

    Examples
    --------
    >>> round(time_optimal_rise_s(SINGLE_MODEL, 0.25 * 42.0) * 1e3)
    37

    """
    lim = model.limits
    p, k, k10 = 0.0, 0, None
    while p < 0.9 * p_target_bar:
        if k10 is None and p >= 0.1 * p_target_bar:
            k10 = k
        reg = model.region(p)
        p = reg.pole * p + reg.gain_bar_per_ma * max(0.0, lim.u_max_ma - reg.u_dz_ma)
        k += 1
        if k > 10_000_000:
            raise K2GenError("p_target_bar", "reachable at U_max", p_target_bar)
    if k10 is None:
        k10 = k
    return (k - k10) * lim.ts_s
