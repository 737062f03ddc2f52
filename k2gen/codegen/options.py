"""What the integrator chooses at codegen: which calibration object the A2L names, byte order."""

from __future__ import annotations

import re
from dataclasses import dataclass

from k2gen.errors import K2GenError

_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
#: C99's keywords (6.4.1): an identifier that is one of them cannot name an object
C99_KEYWORDS = frozenset([
    "auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else",
    "enum", "extern", "float", "for", "goto", "if", "inline", "int", "long", "register",
    "restrict", "return", "short", "signed", "sizeof", "static", "struct", "switch", "typedef",
    "union", "unsigned", "void", "volatile", "while", "_Bool", "_Complex", "_Imaginary"])


def c_identifier(name: str, field: str) -> str:
    """``name`` when it is a C identifier, else a K2GenError naming ``field``.

    Examples
    --------
    >>> c_identifier("k2_calib_ram", "--calib-symbol")
    'k2_calib_ram'
    >>> c_identifier("2calib", "--calib-symbol")
    Traceback (most recent call last):
    ...
    k2gen.errors.K2GenError: --calib-symbol = '2calib' is invalid: allowed a C identifier ...

    """
    if not _IDENTIFIER.fullmatch(name) or name in C99_KEYWORDS:
        raise K2GenError(field, "a C identifier (letters, digits and _, not starting with a "
                         "digit, not a keyword)", name)
    return name


@dataclass(frozen=True)
class CodegenOptions:
    """The integrator's choices that change the A2L, the header comment and the guide.

    Parameters
    ----------
    calib_symbol : str, optional
        The RAM instance of ``<prefix>_calib`` the step reads (``codegen --calib-symbol``);
        the A2L's CHARACTERISTICs then name ``<calib_symbol>.<field>``. None: page switching,
        the CHARACTERISTICs name ``<prefix>_calib_default``.
    big_endian : bool
        The target stores multi-byte values most significant byte first (PowerPC e200):
        the A2L's BYTE_ORDER is MSB_FIRST instead of MSB_LAST.

    """

    calib_symbol: str | None = None
    big_endian: bool = False

    def __post_init__(self) -> None:
        if self.calib_symbol is not None:
            c_identifier(self.calib_symbol, "--calib-symbol")

    def calib_object(self, prefix: str) -> str:
        """The C object the A2L's CHARACTERISTICs and the guide's example name."""
        return self.calib_symbol or f"{prefix}_calib_default"

    @property
    def page_switching(self) -> bool:
        """Whether the A2L names the const default (the reference page a RAM page overlays)."""
        return self.calib_symbol is None

    @property
    def byte_order(self) -> str:
        """ASAP2's BYTE_ORDER keyword: MSB_LAST is little-endian, MSB_FIRST big-endian."""
        return "MSB_FIRST" if self.big_endian else "MSB_LAST"


DEFAULT_OPTIONS = CodegenOptions()
