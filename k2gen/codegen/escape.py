"""The one place where text becomes part of generated C: every ``{{ }}`` of a C template.

A C template's values pass through :func:`c_comment_text` when they are rendered (the
environment's ``finalize``, :mod:`k2gen.codegen.render`), so a string from a model file,
the command line or a spec (a name, a unit, a doc) can only ever be comment text: it
cannot close the comment (``*/``), open another, splice a line (a backslash or the
trigraph ``??/``), start a line (newline, other control characters, NUL) or hide text
(Unicode's format characters, such as the bidirectional overrides of "Trojan Source").
What is code (an identifier, a literal, CasADi's function bodies)
is marked :class:`Code` by the context that builds it and is written as it is.
"""

from __future__ import annotations

import unicodedata
from typing import Any

#: Unicode categories that do not print: control, format, surrogate, private, unassigned,
#: line and paragraph separators
_HIDDEN = frozenset({"Cc", "Cf", "Cs", "Co", "Cn", "Zl", "Zp"})


class Code(str):
    """Text that is C code (or a preprocessor line) and is written unchanged."""

    __slots__ = ()


def c_comment_text(value: Any) -> Any:
    r"""``value`` made safe inside a C block comment; :class:`Code` and non-strings unchanged.

    Printable characters stay (UTF-8 outside ASCII: a comment may say §); ASCII control
    characters (newline, tab, NUL) become a space; a backslash, ``?`` after ``?`` and the
    other non-printing characters (Unicode's control, format, separator, private and
    unassigned ones) become ``<U+XXXX>``; ``*/`` and ``/*`` are split by a space.

    Examples
    --------
    >>> c_comment_text("v */ int evil = 1; /*\n#define X 1 \\ é \u202e")
    'v * / int evil = 1; / * #define X 1 <U+005C> é <U+202E>'

    """
    if isinstance(value, Code) or not isinstance(value, str):
        return value
    out = []
    for ch in value:
        code = ord(ch)
        if code < 32 or code == 127:
            out.append(" ")
        elif (ch == "\\" or (ch == "?" and out and out[-1] == "?")
              or (code > 126 and unicodedata.category(ch) in _HIDDEN)):
            out.append(f"<U+{code:04X}>")
        elif ch == "/" and out and out[-1].endswith("*") or ch == "*" and out and out[-1] == "/":
            out.append(" " + ch)
        else:
            out.append(ch)
    return "".join(out)
