"""Argument types of ``python -m k2gen``: every option checked before a heavy import.

Each function is an argparse ``type=``: it returns the value or raises
``argparse.ArgumentTypeError``, which the parser prints on one line after the option the
user typed (``argument --u-max: ...``), with exit 2. Nothing here imports CasADi, scipy
or Dask, so a wrong argument is answered at once.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import socket
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

from k2gen.campaign.cluster import SCHEDULER_TIMEOUT_S

#: the schemes of a Dask scheduler address
SCHEDULER_SCHEMES = ("tcp", "tls")


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is invalid: allowed a finite number")
    return value


def valve_limit(name: str) -> Callable[[str], float]:
    """A number in the model file's range of ``name`` (``LIMIT_RANGES``: lo < x <= hi)."""
    from k2gen.actuator.model import LIMIT_RANGES

    lo, hi = LIMIT_RANGES[name]

    def check(text: str) -> float:
        value = _number(text)
        if not lo < value <= hi:
            raise argparse.ArgumentTypeError(f"{text!r} is invalid: allowed {lo:g} < x <= {hi:g}")
        return value
    return check


def float_in(lo: float, hi: float) -> Callable[[str], float]:
    """A finite number in [lo, hi]."""
    def check(text: str) -> float:
        value = _number(text)
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{text!r} is invalid: allowed {lo:g} .. {hi:g}")
        return value
    return check


def int_in(lo: int, hi: int) -> Callable[[str], int]:
    """An integer in [lo, hi]."""
    def check(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{text!r} is invalid: allowed {lo} .. {hi}")
        return value
    return check


def nonempty(text: str) -> str:
    """A path or a name as typed, refused when empty (``--out ''`` wrote into the folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"{text!r} is invalid: allowed a non-empty path or name")
    return text


def _no_file_above(text: str, folder: Path, allowed: str) -> None:
    """Refuse ``text`` when ``folder``, or the nearest of its parents that exists, is a file."""
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if folder.exists() and not folder.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is invalid: allowed {allowed} "
                                         f"({str(folder)!r} is a file)")


def output_file(text: str) -> str:
    """A file to write: no folder in its place, and its folder exists or can be made.

    Checked when the command line is read, so that a page that takes minutes is not
    computed for a path it cannot be written to.
    """
    path = Path(nonempty(text))
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a folder: allowed a file to write")
    _no_file_above(text, path.parent, "a file in a folder")
    return text


def output_dir(text: str) -> str:
    """A folder to write into (made if missing): no file in its place or above it."""
    _no_file_above(text, Path(nonempty(text)), "a folder")
    return text


def input_file(text: str) -> str:
    """An existing, readable, non-empty regular file (its content is checked by its reader)."""
    path = Path(text)
    if not path.exists():
        raise argparse.ArgumentTypeError(f"{text!r}: no such file")
    if not path.is_file():
        raise argparse.ArgumentTypeError(f"{text!r} is not a regular file")
    try:
        with path.open("rb") as fh:
            empty = not fh.read(1)
    except OSError as exc:
        raise argparse.ArgumentTypeError(f"{text!r} cannot be read ({exc.strerror})") from None
    if empty:
        raise argparse.ArgumentTypeError(f"{text!r} is empty")
    return text


def read_text_file(path: str, what: str) -> str:
    """The text of a UTF-8 file; raises ArgumentTypeError naming ``what`` it should be."""
    try:
        return Path(input_file(path)).read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise argparse.ArgumentTypeError(f"{path!r} is not UTF-8 text ({what})") from None


def json_object_file(text: str) -> dict[str, Any]:
    """A UTF-8 JSON file holding one object."""
    return json_object(read_text_file(text, "a JSON object"), text)


def json_object(text: str, where: str | None = None) -> dict[str, Any]:
    """JSON text holding one object."""
    try:
        doc = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        detail = f"line {exc.lineno} column {exc.colno}: {exc.msg}" if isinstance(
            exc, json.JSONDecodeError) else "nested too deep"
        raise argparse.ArgumentTypeError(
            f"{where or _short(text)} is not valid JSON ({detail})") from None
    if not isinstance(doc, dict):
        raise argparse.ArgumentTypeError(f"{where or _short(text)} is not a JSON object")
    return doc


def _short(text: str, n: int = 60) -> str:
    return repr(text if len(text) <= n else text[:n] + "...")


def scheduler_address(text: str) -> str:
    """A Dask scheduler address ``tcp://HOST:PORT`` (``tls://`` too); not yet contacted."""
    try:
        parts = urlsplit(text)
        port = parts.port
    except ValueError:
        port, parts = None, None
    if (parts is None or parts.scheme not in SCHEDULER_SCHEMES or not parts.hostname
            or port is None or not 0 < port < 65536 or parts.path not in ("", "/")):
        raise argparse.ArgumentTypeError(
            f"{_short(text)} is invalid: allowed tcp://HOST:PORT or tls://HOST:PORT")
    return text


def check_scheduler_reachable(address: str, timeout_s: float = SCHEDULER_TIMEOUT_S) -> str | None:
    """None when the scheduler's port accepts a connection within ``timeout_s``, else why not."""
    parts = urlsplit(address)
    try:
        with socket.create_connection((parts.hostname, parts.port), timeout=timeout_s):
            return None
    except OSError as exc:
        return exc.strerror or type(exc).__name__


#: separators of a list of controllers: commas and spaces, in any mix
_LIST_SEP = re.compile(r"[\s,]+")


def name_list(values: Sequence[str] | str) -> list[str]:
    """Names given as ``a b``, ``a,b`` or ``a, b`` (one or many arguments), in order."""
    items = [values] if isinstance(values, str) else list(values)
    return [n for item in items for n in _LIST_SEP.split(item) if n]
