"""What each hydraulic effect costs the controllers on the hydraulics envelope (docs/hydraulics.md).

The same draw of the hydraulics envelope, run again with one effect of docs/requirements.md
§8 turned off (*without*) and with every effect but one turned off (*only*), per base
model: what each effect costs alone, and what it costs among the others. An effect is
turned off by setting its fields to :class:`~k2gen.actuator.plant.Perturbations`'
defaults (the plant without it), so every other draw of the sample (its §7 perturbations,
its noise seed) stays the same. The same draw again with the pressure measured elsewhere
(:data:`SENSOR_VARIANTS`) says how much of it is the measurement's path.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

from k2gen.actuator.envelope import BASE_MODELS, EnvelopeSample
from k2gen.actuator.plant import Perturbations
from k2gen.campaign.runner import LEVELS, run_chunk
from k2gen.errors import K2GenError
from k2gen.studies.hydraulics_alternatives import hydraulics_criterion

#: the effects of §8, each with the perturbation fields it draws (every field of
#: :data:`~k2gen.actuator.envelope.HYDRAULIC_RANGES` once)
EFFECTS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("fill", ("fill_volume_ma_s",)),
    ("dump", ("dump_ratio",)),
    ("flow limit", ("flow_limit_bar_per_s",)),
    ("line", ("line_freq_hz", "line_damping")),
    ("sensor filter", ("sensor_filter_s",)),
    ("leak", ("leak_drop_frac", "leak_time_s")),
)
_OFF = {f.name: f.default for f in dataclasses.fields(Perturbations)}


def variants() -> list[tuple[str, frozenset[str]]]:
    """The page's columns: (label, the effects turned off), every effect on first.

    Examples
    --------
    >>> [label for label, _ in variants()][:3]
    ['every effect', 'without fill', 'without dump']
    >>> sorted(dict(variants())['only line'])[:2]
    ['dump', 'fill']

    """
    names = [name for name, _ in EFFECTS]
    out = [("every effect", frozenset())]
    out += [(f"without {n}", frozenset({n})) for n in names]
    out += [(f"only {n}", frozenset(names) - {n}) for n in names]
    out.append(("none (§7 alone)", frozenset(names)))
    return out


def without(sample: EnvelopeSample, effects: frozenset[str]) -> EnvelopeSample:
    """``sample`` with the named ``effects`` off (their fields at the plant's defaults)."""
    names = [n for n, _ in EFFECTS]
    for name in sorted(effects - set(names)):
        raise K2GenError("effect", "one of " + ", ".join(names), name)
    off = {f: _OFF[f] for name, fields in EFFECTS if name in effects for f in fields}
    return dataclasses.replace(sample, pert=dataclasses.replace(sample.pert, **off))


#: per controller, per column label (of :func:`variants` or :data:`SENSOR_VARIANTS`), per
#: base model: §7 + §8 % (None: no reachable run)
Rates = dict[str, dict[str, dict[str, float | None]]]


def _rate(rows: Sequence[Mapping], base: str) -> float | None:
    reach = [r for r in rows if r["reachable"] and r["base"] == base]
    if not reach:
        return None
    return 100.0 * sum(hydraulics_criterion(r) for r in reach) / len(reach)


def measure_effects(prefixes: Sequence[str], samples: Sequence[EnvelopeSample],
                    levels: tuple[float, ...] = LEVELS) -> Rates:
    """Each controller (default calibration) on ``samples`` under every column of :func:`variants`.

    ``samples`` is a draw of the hydraulics envelope; each column runs it at ``levels``
    (fractions of P_max) with its effects off.
    """
    out: Rates = {}
    for prefix in prefixes:
        out[prefix] = {}
        for label, off in variants():
            rows = run_chunk(prefix, [without(s, off) for s in samples], levels=levels)
            out[prefix][label] = {b: _rate(rows, b) for b in BASE_MODELS}
    return out


#: where the loop measures the pressure: (label, ``BatchPlant``'s ``sensor_at``, the sensor
#: filter off); the criterion judges the clutch pressure in each
SENSOR_VARIANTS: tuple[tuple[str, str, bool], ...] = (
    ("at the clutch (§8)", "clutch", False),
    ("at the clutch, no filter", "clutch", True),
    ("at the valve", "valve", False),
    ("at the valve, no filter", "valve", True),
)
#: the columns of :func:`variants` that are the runs at the clutch, per filter off
_AT_THE_CLUTCH = {False: "every effect", True: "without sensor filter"}


def measure_sensor(prefixes: Sequence[str], samples: Sequence[EnvelopeSample],
                   effects: Rates, levels: tuple[float, ...] = LEVELS) -> Rates:
    """Each controller (default calibration) on ``samples`` per :data:`SENSOR_VARIANTS`.

    The columns at the clutch are those runs of ``effects`` (:func:`measure_effects` on the
    same ``samples`` and ``levels``); the ones at the valve are run here.
    """
    out: Rates = {}
    for prefix in prefixes:
        out[prefix] = {}
        for label, sensor_at, no_filter in SENSOR_VARIANTS:
            if sensor_at == "clutch":
                out[prefix][label] = effects[prefix][_AT_THE_CLUTCH[no_filter]]
                continue
            off = frozenset({"sensor filter"}) if no_filter else frozenset()
            rows = run_chunk(prefix, [without(s, off) for s in samples], levels=levels,
                             sensor_at=sensor_at)
            out[prefix][label] = {b: _rate(rows, b) for b in BASE_MODELS}
    return out


def sensor_summary(rates: Rates) -> str:
    """What the sensor table says, from its own figures, per base and per controller."""
    (clutch, _, _), (bare, _, _), (valve, _, _), (both, _, _) = SENSOR_VARIANTS
    parts = [f"on the {b} base {_span(rates, clutch, b)} at the clutch, {_span(rates, bare, b)} "
             f"there without the filter, {_span(rates, valve, b)} at the valve and "
             f"{_span(rates, both, b)} at the valve without it" for b in BASE_MODELS]
    behind = sorted(p for p, by in rates.items() for b in BASE_MODELS
                    if by[valve][b] is not None and by[clutch][b] is not None
                    and by[valve][b] <= by[clutch][b])
    gain = ("At the valve every controller passes more than at the clutch on both bases."
            if not behind else
            "At the valve these pass no more than at the clutch on some base: "
            + ", ".join(sorted(set(behind))) + ".")
    return "Over the controllers, the runs pass " + "; ".join(parts) + ". " + gain


def _cell(rates: Mapping[str, float | None]) -> str:
    return " / ".join("n/a" if rates[b] is None else f"{rates[b]:.0f}" for b in BASE_MODELS)


def effect_lines(rates: Rates, labels: Sequence[str] | None = None) -> list[str]:
    """The table: a line per controller, a cell per column, "single / three-region" %.

    ``labels`` are the columns, by default those of :func:`variants`.
    """
    labels = list(labels or [label for label, _ in variants()])
    lines = ["| controller | " + " | ".join(labels) + " |", "|---|" + "---|" * len(labels)]
    for prefix, by_label in rates.items():
        lines.append(f"| {prefix} | " + " | ".join(_cell(by_label[lb]) for lb in labels) + " |")
    return lines


def _span(rates: Rates, label: str, base: str) -> str:
    values = [by[label][base] for by in rates.values() if by[label][base] is not None]
    return f"{min(values):.0f}-{max(values):.0f} %" if values else "n/a"


def costliest(rates: Rates, base: str) -> str:
    """The effect whose *only* column is lowest on ``base``, averaged over the controllers."""
    def mean_only(name: str) -> float:
        values = [v for by in rates.values() if (v := by[f"only {name}"][base]) is not None]
        # an effect with no reachable run says nothing: it cannot be the costliest
        return sum(values) / len(values) if values else float("inf")
    return min((n for n, _ in EFFECTS), key=mean_only)


def effect_summary(rates: Rates) -> str:
    """What the table says, from its own figures: the effect that costs most per base."""
    parts = []
    for base in BASE_MODELS:
        name = costliest(rates, base)
        parts.append(
            f"on the {base} base the {name} costs most alone ({_span(rates, f'only {name}', base)} "
            f"with only it, {_span(rates, 'none (§7 alone)', base)} with none), and "
            f"without it the runs pass {_span(rates, f'without {name}', base)} against "
            f"{_span(rates, 'every effect', base)} with every effect")
    return "Over the controllers, " + "; ".join(parts) + "."
