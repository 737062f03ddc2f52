"""The controllers k2gen generates, by prefix."""

from __future__ import annotations

from collections.abc import Callable
from functools import cache

from k2gen.controllers import ampc
from k2gen.controllers.spec import ControllerSpec
from k2gen.errors import K2GenError

#: prefix -> (builder, C real type)
CONTROLLERS: dict[str, tuple[Callable[..., ControllerSpec], str]] = {
    "k2_ampc": (ampc.make_spec, "double"),
    "k2_ampc_f32": (ampc.make_spec, "float"),
}


@cache
def get_spec(prefix: str) -> ControllerSpec:
    """The spec of the controller ``prefix`` (built once per process).

    Raises
    ------
    K2GenError
        When ``prefix`` is not a known controller.

    """
    if prefix not in CONTROLLERS:
        raise K2GenError("controller", f"one of {sorted(CONTROLLERS)}", prefix)
    builder, real = CONTROLLERS[prefix]
    return builder(prefix=prefix, real=real)
