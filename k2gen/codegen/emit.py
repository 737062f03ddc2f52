"""C of the CasADi functions of a controller, by k2gen's own emitter (:mod:`.sx_c`).

Each function of the controller (``step`` and ``init``, or the stages of a staged step)
becomes one static C function; the rendered ``<prefix>_step``/``<prefix>_init`` call them
directly, so that the compiler can inline them and the only exported symbols are the
contract's.
"""

from __future__ import annotations

import casadi as ca

from k2gen.codegen.escape import Code
from k2gen.codegen.sx_c import function_c
from k2gen.controllers.spec import ControllerSpec

#: the functions that compute the next state: input 0 is the state ``x`` and output 0
#: ``x_next``, which the rendered step points at the state itself (no copy)
UPDATES_STATE = ("step", "finish")
STATE_IN_PLACE = (0, 0)


def casadi_functions(spec: ControllerSpec) -> list[tuple[str, ca.Function]]:
    """(role, function) in the order they are generated.

    ``step`` and ``init``, or for a controller with an iterative solver ``prepare``,
    ``iterate``, ``finish`` and ``init``.
    """
    if spec.solver is None:
        return [("step", spec.step), ("init", spec.init)]
    st = spec.solver
    return [("prepare", st.prepare), ("iterate", st.iterate), ("finish", st.finish),
            ("init", spec.init)]


def static_names(spec: ControllerSpec) -> dict[str, str]:
    """Role -> name of its static C function."""
    return {role: f"{spec.prefix}_casadi_f{i}"
            for i, (role, _) in enumerate(casadi_functions(spec))}


def emit_casadi_c(spec: ControllerSpec) -> str:
    """The static C functions of ``spec``, to go into ``<prefix>.c`` after its header.

    They compute in ``<prefix>_real``; the float32 twin's literals and libm calls are
    single precision. Each that reads the calibration (all but the solver's iteration)
    takes it as one input, the vector of the state's slot, so that a call needs one
    pointer for it, not one per field.
    """
    names = static_names(spec)
    parts = ["#include <math.h>", "#include <stdbool.h>", ""]
    parts += [function_c(fn, names[role], spec.real, f"{spec.prefix}_real",
                         STATE_IN_PLACE if role in UPDATES_STATE else None)
              for role, fn in casadi_functions(spec)]
    return Code("\n".join(parts))
