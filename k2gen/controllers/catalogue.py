"""The catalogue of controller architectures: the one list every other list is read from.

An :class:`Architecture` is one entry: how its spec is built, the precisions it is generated
in, whether it ships, the thesis result it is set against, what it may cost and whether a
hand-written twin of its law exists. A generated controller is an architecture in one
precision (:class:`Controller`), named ``<name>`` in float64 and ``<name>_f32`` in float32.
Suites, studies, campaigns, tests, the CLI's choices and the reports take their controllers
from here; a new architecture is one module and one entry (or a :func:`temporary_entry` in a
test), and codegen works before its budgets are measured.

Examples
--------
>>> controller("k2_ampc_f32").real
'float'
>>> controller("k2_ampc_f32").architecture.name
'k2_ampc'
>>> "k2_cmpc" in shipped_names()
True

"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cache
from typing import TYPE_CHECKING, Any

from k2gen.budgets import Budget
from k2gen.controllers.mmpc_table import N_MODELS
from k2gen.errors import K2GenError

if TYPE_CHECKING:  # the catalogue is read without CasADi: the CLI checks names before
    from k2gen.actuator.model import HammersteinModel
    from k2gen.controllers.spec import ControllerSpec

#: precision -> the suffix of its controller's name (float64 carries none)
SUFFIX = {"double": "", "float": "_f32"}


@dataclass(frozen=True)
class ThesisReference:
    """The thesis's result an architecture is set against: steps from 0.

    ``steps`` maps the level in % of P_max to (overshoot %, T_r ms, T_s ms).
    """

    label: str
    steps: Mapping[int, tuple[float, float, float]]


#: Tables 1, 3 and 4 of the thesis, steps from 0
THESIS_AMPC = ThesisReference("adaptive MPC (Table 4)", {
    25: (7.4, 77.49, 350.0), 50: (9.5, 108.38, 273.4), 75: (6.95, 262.2, 385.74)})
THESIS_MULTI_MPC = ThesisReference("multi-MPC (Table 1)", {
    25: (4.7, 111.0, 111.0), 50: (3.19, 192.0, 192.0), 75: (2.7, 581.0, 581.0)})
#: Table 3 (Table 4 prints 281.86 ms for the 50 % settling time; Table 3 is taken)
THESIS_ALQR = ThesisReference("adaptive LQR (Table 3)", {
    25: (9.6, 117.63, 373.84), 50: (12.0, 125.24, 181.86), 75: (26.66, 282.5, 743.87)})


@dataclass(frozen=True)
class Cost:
    """What one controller may cost: on its emulated ECU target and on x86.

    ``x86_instructions_per_step`` is the callgrind count at -O2 that the host test holds
    (about 8 % above the measured figure in ``docs/bench.md``).
    """

    target: Budget
    x86_instructions_per_step: int


@dataclass(frozen=True)
class Architecture:
    """One controller architecture of the catalogue.

    Attributes
    ----------
    name : str
        The float64 controller's prefix; the float32 twin is ``<name>_f32``.
    title : str
        What it is, in a few words (the README's controller table).
    builder : callable or str
        ``builder(prefix=..., real=..., **options) -> ControllerSpec``, or its place as
        ``"module:function"``, imported when a spec is built (so that the catalogue is
        read without importing CasADi).
    options : mapping
        Keyword arguments of the builder that select this architecture.
    page : str
        The doc page that measures it.
    precisions : tuple of str
        C real types it is generated in, ``"double"`` first.
    shipped : bool
        Whether it is part of the product (the robustness campaigns, the soak, the docs).
    thesis : ThesisReference or None
        The thesis's result of the same architecture; None: no thesis column.
    costs : mapping
        Precision -> :class:`Cost`; a precision without one is "not measured yet".
    hand_written : tuple of str or None
        The defines that select this law in ``c_harness/k2_ampc_baseline.c``; None when no
        hand-written twin of the law exists.
    model_keyword : str or None
        How the builder takes a model file's valve: None, as its limits and the valve
        bank's one base (``limits=, bases=``); else the keyword it takes the model by.
    regions_needed : int or None
        The number of regions a model must have for the architecture (k2_mmpc's switch
        needs three); None: any.

    """

    name: str
    title: str
    builder: Callable[..., ControllerSpec] | str
    page: str
    precisions: tuple[str, ...] = ("double", "float")
    shipped: bool = True
    thesis: ThesisReference | None = None
    costs: Mapping[str, Cost] = field(default_factory=dict)
    hand_written: tuple[str, ...] | None = None
    options: Mapping[str, Any] = field(default_factory=dict)
    model_keyword: str | None = None
    regions_needed: int | None = None

    def prefix(self, real: str) -> str:
        """The controller's name in precision ``real``."""
        return self.name + SUFFIX[real]

    @property
    def prefixes(self) -> tuple[str, ...]:
        """Every controller of this architecture, float64 first."""
        return tuple(self.prefix(r) for r in self.precisions)

    def fits_model(self, model: HammersteinModel) -> bool:
        """Whether the architecture can be generated for ``model``."""
        return self.regions_needed is None or len(model.regions) == self.regions_needed

    def build(self, prefix: str, real: str, model: HammersteinModel | None = None
              ) -> ControllerSpec:
        """The spec of ``prefix``, for ``model``'s valve when one is given."""
        builder = self.builder
        if isinstance(builder, str):
            module, _, name = builder.partition(":")
            builder = getattr(importlib.import_module(module), name)
        kwargs: dict[str, Any] = dict(self.options)
        if model is not None and self.model_keyword is None:
            kwargs.update(limits=model.limits, bases=(model,))
        elif model is not None:
            kwargs[self.model_keyword] = model
        return builder(prefix=prefix, real=real, **kwargs)


@dataclass(frozen=True)
class Controller:
    """One generated controller: an architecture in one precision."""

    prefix: str
    architecture: Architecture
    real: str

    @property
    def cost(self) -> Cost | None:
        """Its budgets, or None while they are not measured yet."""
        return self.architecture.costs.get(self.real)

    @property
    def budget(self) -> Budget | None:
        """Its budget on the emulated ECU target, or None while not measured yet."""
        return None if self.cost is None else self.cost.target

    @property
    def float64(self) -> str:
        """The float64 controller of the same architecture."""
        return self.architecture.prefix("double")

    def twin(self, real: str) -> str:
        """The controller of the same architecture in precision ``real``."""
        return self.architecture.prefix(real)


def _ampc(name: str, estimator: str, title: str, costs: Mapping[str, Cost],
          hand_written: tuple[str, ...]) -> Architecture:
    return Architecture(name, title, "k2gen.controllers.ampc:make_spec",
                        "docs/estimators.md" if estimator != "ng" else "docs/robustness.md",
                        thesis=THESIS_AMPC, costs=costs, hand_written=hand_written,
                        options={"estimator": estimator})


def _costs(double: tuple[Budget, int], single: tuple[Budget, int]) -> dict[str, Cost]:
    return {"double": Cost(*double), "float": Cost(*single)}


B = Budget
#: the budgets sit about 9 % above what the controllers measure today (on the emulated
#: Cortex-M7 for float64, Cortex-M4F for float32: k2gen.native.build.CROSS_TARGETS), so a
#: regression fails CI before it reaches an integrator's task budget. They include the C
#: contract around the step (issue 24: the calibration read once into one of two slots,
#: checked, the last valid one kept, the state checked): about 300 instructions, 1.5 kB of
#: code and 32-40 bytes of stack per step on the adaptive MPCs, its cost beside the
#: figures before it in docs/ecu-report.md
ENTRIES: tuple[Architecture, ...] = (
    # the adaptive MPCs: within 1.2x of their hand-written twins on target (issue 16)
    _ampc("k2_ampc", "ng", "adaptive MPC, normalized-gradient estimate",
          _costs((B(2540, 2660, 14400, 832), 2210), (B(2570, 2620, 13100, 408), 2200)), ()),
    _ampc("k2_ampc_ug", "ug", "adaptive MPC, unnormalized-gradient estimate",
          _costs((B(2580, 2660, 14350, 832), 2190), (B(2580, 2620, 13100, 408), 2190)),
          ("K2B_EST_UG",)),
    _ampc("k2_ampc_kf", "kf", "adaptive MPC, Kalman-filter estimate",
          _costs((B(2670, 2750, 14900, 904), 2320), (B(2660, 2710, 13700, 432), 2300)),
          ("K2B_EST_KF",)),
    _ampc("k2_ampc_ff", "ff", "adaptive MPC, forgetting-factor estimate",
          _costs((B(2640, 2710, 14750, 912), 2320), (B(2640, 2660, 13600, 432), 2290)),
          ("K2B_EST_FF",)),
    # the valve bank and at most 21 dual active-set steps, ended once the QP is solved
    # (issue 28): mean and max are what the PIL run and the bench measure (most samples take
    # one step). The max is the PIL run's largest sample, not the worst case: every step run
    # costs about 5x the mean on x86 (28,382 at Hp = 20, docs/qp-bench.md), not measured
    # on target yet. Issue 28's 512-byte frame: k2_cmpc_f32 408 (make ecu)
    Architecture("k2_cmpc", "constrained horizon MPC, QP by a dual active set",
                 "k2gen.controllers.cmpc:make_spec",
                 "docs/cmpc.md", thesis=THESIS_MULTI_MPC,
                 costs=_costs((B(6790, 12820, 26500, 1040), 6400),
                              (B(6700, 15400, 24150, 512), 6450))),
    # the valve bank in front of the Riccati solve (issue 14)
    Architecture("k2_alqr", "adaptive LQR, Riccati by doubling", "k2gen.controllers.alqr:make_spec",
                 "docs/alqr.md", thesis=THESIS_ALQR,
                 costs=_costs((B(4000, 4060, 16500, 888), 4160),
                              (B(4080, 4100, 15000, 424), 4160))),
    # k2_cmpc's QP behind the thesis's switch (issue 14); issue 12 asked at most 60k. Issue
    # 28's 512-byte frame: its float32 twin's budget is 512. Issue 27 left each controller
    # only its slew bound (five fields each before), picked by a chain of selections, and the
    # switch two latch counts (eight latches before): make ecu measured M7 6,305 / 9,880 per
    # step, 26,248 bytes, 952 of stack (6,789 / 10,360, 29,372, 1,728 before), M4F 6,596 /
    # 10,320, 25,148, 400 (7,133 / 10,840, 29,084, 480), make bench x86 5,985 and 6,452
    # (6,606, 7,065); the budgets are about 8 % above, the maxima with k2_cmpc's margins
    Architecture("k2_mmpc", "multi-MPC, the thesis's switch on k2_cmpc's QP",
                 "k2gen.controllers.mmpc:make_spec",
                 "docs/mmpc.md", thesis=THESIS_MULTI_MPC,
                 costs=_costs((B(6820, 13200, 28500, 1030), 6500),
                              (B(7140, 16000, 27500, 512), 7000)),
                 model_keyword="model", regions_needed=N_MODELS),
)

_entries: dict[str, Architecture] = {a.name: a for a in ENTRIES}


def architectures(shipped_only: bool = False) -> tuple[Architecture, ...]:
    """The catalogue's architectures in catalogue order."""
    return tuple(a for a in _entries.values() if a.shipped or not shipped_only)


def architecture(name: str) -> Architecture:
    """The architecture called ``name`` (its float64 prefix).

    Raises
    ------
    K2GenError
        When no architecture has that name.

    """
    if name not in _entries:
        raise K2GenError("architecture", f"one of {sorted(_entries)}", name)
    return _entries[name]


def controllers() -> dict[str, Controller]:
    """Every generated controller by prefix, in catalogue order, float64 before float32."""
    return {a.prefix(r): Controller(a.prefix(r), a, r)
            for a in _entries.values() for r in a.precisions}


def prefixes(real: str | None = None, shipped_only: bool = False) -> list[str]:
    """The controllers' prefixes, sorted; only those of precision ``real`` when given."""
    return sorted(c.prefix for c in controllers().values()
                  if (real is None or c.real == real)
                  and (c.architecture.shipped or not shipped_only))


def shipped_names() -> tuple[str, ...]:
    """The shipped architectures' float64 prefixes, in catalogue order."""
    return tuple(a.name for a in architectures(shipped_only=True))


def controller(prefix: str) -> Controller:
    """The generated controller called ``prefix``.

    Raises
    ------
    K2GenError
        When ``prefix`` is not a controller of the catalogue.

    """
    known = controllers()
    if prefix not in known:
        raise K2GenError("controller", f"one of {sorted(known)}", prefix)
    return known[prefix]


@cache
def get_spec(prefix: str) -> ControllerSpec:
    """The spec of the controller ``prefix`` (built once per process).

    Raises
    ------
    K2GenError
        When ``prefix`` is not a controller of the catalogue.

    """
    c = controller(prefix)
    return c.architecture.build(prefix, c.real)


@contextmanager
def temporary_entry(entry: Architecture) -> Iterator[Architecture]:
    """Add ``entry`` to the catalogue for the duration of a ``with`` block.

    For tests and experiments: an architecture that lives in a module of its own is in
    every list of controllers while the block runs, and gone after it.
    """
    if entry.name in _entries:
        raise K2GenError("architecture", "a name not yet in the catalogue", entry.name)
    _entries[entry.name] = entry
    try:
        yield entry
    finally:
        del _entries[entry.name]
        get_spec.cache_clear()
