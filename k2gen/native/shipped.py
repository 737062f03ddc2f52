"""The files k2gen reads beside its code: the C it compiles at run time, and the templates.

A checkout keeps them at its top (``c_harness/``, ``templates/``); a wheel carries them
inside the package (``k2gen/c_harness/``, ``k2gen/templates/``: ``force-include`` in
``pyproject.toml``). The wheel holds what the user's commands compile: the batch driver
(``campaign``), the PIL harness of the Cortex-M (start-up, linker script, ``pil_io``, driver)
with the hand-written twin it runs beside each adaptive MPC, and the MISRA deviations
(``ecu``). The developer's benches (``bench_main.c``, ``qp_bench/``) stay in the checkout.
"""

from __future__ import annotations

from pathlib import Path, PurePosixPath

from k2gen.errors import K2GenError

#: the installed package (``site-packages/k2gen``), or ``k2gen/`` of a checkout
PACKAGE_DIR = Path(__file__).resolve().parents[1]
#: the checkout's top, when k2gen runs from one (an editable install or the source tree)
CHECKOUT_DIR = PACKAGE_DIR.parent


def shipped_path(relative: str) -> Path:
    """Where a shipped file or folder is: the installed package's copy, else the checkout's.

    Parameters
    ----------
    relative : str
        The path in a checkout, ``/``-separated: ``"c_harness/batch/batch_step.c"``,
        ``"templates"``.

    Returns
    -------
    Path
        Under ``k2gen/`` when the package carries the top folder (a wheel), else under the
        checkout.

    Raises
    ------
    K2GenError
        When it is not there: a developer's file that the wheel does not carry, or a
        broken installation.

    Examples
    --------
    >>> shipped_path("c_harness/batch/batch_step.c").name
    'batch_step.c'

    """
    parts = PurePosixPath(relative).parts
    installed = (PACKAGE_DIR / parts[0]).is_dir()
    path = (PACKAGE_DIR if installed else CHECKOUT_DIR).joinpath(*parts)
    if not path.exists():
        raise K2GenError(relative, "a file of a checkout of k2gen, or of its wheel (which "
                         "carries what codegen, sil, campaign and ecu read; bench and "
                         "qp-bench run from a checkout)", str(path))
    return path
