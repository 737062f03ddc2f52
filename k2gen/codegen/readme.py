"""Context of ``generated/README.md``, the integrator's page: API, units, calibration, budgets."""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

import casadi as ca

from k2gen import __version__
from k2gen.budgets import Budget
from k2gen.codegen.context import state_bytes
from k2gen.codegen.options import DEFAULT_OPTIONS, CodegenOptions
from k2gen.controllers.catalogue import controller
from k2gen.controllers.spec import ControllerSpec
from k2gen.native.build import (
    BUILD_LINE,
    COMMON_FLAGS,
    CROSS_FLAGS,
    CROSS_TARGETS,
    FLOAT32_FLAGS,
    STRICT_FLAGS,
)

#: the controller the guide's example shows, when it is generated
EXAMPLE_PREFIX = "k2_ampc"

#: what the README's budget table lists, and in which order
BUDGET_ROWS = (("instructions per step, mean", "mean_instructions_per_step"),
               ("instructions per step, largest sample of the emulated-ECU run (not a bound: "
                "k2_cmpc and k2_mmpc end their solver early)", "max_instructions_per_step"),
               ("code + constant data, bytes", "code_bytes"),
               ("stack, bytes (libm leaves included)", "stack_bytes"))


def budget_rows(budget: Budget | None) -> list[tuple[str, str]]:
    """The budget table's rows; "not measured yet" for a controller without budgets."""
    return [(label, "not measured yet" if budget is None else str(getattr(budget, attr)))
            for label, attr in BUDGET_ROWS]


#: the C99 <math.h> functions the generated C may call
_MATH = re.compile(r"\b(sqrt|fabs|exp|log|pow|sin|cos|tan|atan2?|floor|ceil|fmod|hypot|"
                   r"fmin|fmax)f?\(")


def libm_calls(c_source: str) -> list[str]:
    """The libm functions a generated ``<prefix>.c`` calls, sorted.

    Examples
    --------
    >>> libm_calls("y = sqrt(x) + fabs(z); w = sqrt(v);")
    ['fabs', 'sqrt']

    """
    return sorted({m.group(0)[:-1] for m in _MATH.finditer(c_source)})


def hypothesis_rows(spec: ControllerSpec) -> list[dict[str, Any]]:
    """``out.hypothesis`` decoded: index, base model, delay, current lag (its field)."""
    lag_doc = {f.name: f.doc.split("tau = ")[-1].split(" by default")[0]
               for f in spec.calib if f.name.startswith("lag_pole_")}
    return [{"index": h, "base": hyp.base, "delay": hyp.delay_samples,
             "lag_field": hyp.lag_field, "lag": lag_doc.get(hyp.lag_field, "")}
            for h, hyp in enumerate(spec.hypotheses)]


def readme_context(specs: list[ControllerSpec], options: CodegenOptions = DEFAULT_OPTIONS,
                   sources: Mapping[str, str] | None = None) -> dict[str, Any]:
    """Everything the integrator README prints, for every generated controller.

    ``sources`` maps a prefix to its generated ``<prefix>.c`` (for the libm functions it
    calls).
    """
    controllers = []
    for spec in specs:
        prefix = spec.prefix
        target = CROSS_TARGETS[spec.real]
        controllers.append({
            "prefix": prefix,
            "real": spec.real,
            "summary": spec.summary,
            "target": target.name,
            "qemu": target.qemu_machine,
            "cross_flags": " ".join(COMMON_FLAGS + target.cpu_flags),
            "budget_rows": budget_rows(controller(prefix).budget),
            "ram_bytes": state_bytes(spec),
            "status_bits": spec.status_bits,
            "calib": [{"name": f.name, "unit": f.unit, "allowed": f.allowed(),
                       "default": repr(f.default), "doc": f.doc,
                       "init_only": f.name in spec.init_only} for f in spec.calib],
            "cross_checks": [cc.describe() for cc in spec.cross_checks],
            "outputs": spec.outputs,
            "hypotheses": hypothesis_rows(spec),
            "libm": libm_calls((sources or {}).get(prefix, "")),
            "init_only": list(spec.init_only),
        })
    first = specs[0]
    prefixes = [s.prefix for s in specs]
    example = EXAMPLE_PREFIX if EXAMPLE_PREFIX in prefixes else first.prefix
    return {
        "example": example,
        "calib_object": options.calib_object(example),
        "page_switching": options.page_switching,
        "byte_order": options.byte_order,
        "build_line": BUILD_LINE,
        "k2gen_version": __version__,
        "casadi_version": ca.__version__,
        "actuator": first.actuator,
        "ts": repr(first.limits.ts_s),
        "u_max": repr(first.limits.u_max_ma),
        "p_max": repr(first.limits.p_max_bar),
        "strict_flags": " ".join(COMMON_FLAGS + STRICT_FLAGS),
        "float32_flags": " ".join(FLOAT32_FLAGS),
        "cross_extra": " ".join(CROSS_FLAGS),
        "controllers": controllers,
    }
