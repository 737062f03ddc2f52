"""The one place where text becomes part of a generated file: every ``{{ }}`` of a template.

C templates print through :func:`c_comment_text`, the A2L through :func:`a2l_text`, the
integrator's Markdown guide through :func:`markdown_text` (the environment's ``finalize``,
:mod:`k2gen.codegen.render`, by the template's file type).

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


def _plain(value: str) -> str:
    """Control characters as spaces and comment delimiters split: one line, no ``*/``."""
    text = "".join(" " if ord(ch) < 32 or ord(ch) == 127 else ch for ch in value)
    return text.replace("*/", "* /").replace("/*", "/ *")


def a2l_text(value: Any) -> Any:
    r"""``value`` made safe in the A2L: in a ``"..."`` string and in a ``/* */`` comment.

    One line, no comment delimiter, and backslash and quotes escaped as a2ltool writes
    them; :class:`Code` and non-strings unchanged.

    Examples
    --------
    >>> print(a2l_text('the model\'s "steady" state */ x\n/begin'))
    the model\'s \"steady\" state * / x /begin

    """
    if isinstance(value, Code) or not isinstance(value, str):
        return value
    return _plain(value).replace("\\", "\\\\").replace('"', '\\"').replace("'", "\\'")


def markdown_text(value: Any) -> Any:
    r"""``value`` made safe in a Markdown table cell or line of the integrator's guide.

    One line (a newline would end a table row), ``|`` escaped (it would open a cell), and
    ``<`` before a letter, ``/``, ``!`` or ``?`` written as ``&lt;`` (it would open HTML);
    ``<=`` and the like stay as they are. :class:`Code` and non-strings unchanged.

    Examples
    --------
    >>> markdown_text("a | b <script> 0 <= x\n# heading")
    'a \\| b &lt;script> 0 <= x # heading'

    """
    if isinstance(value, Code) or not isinstance(value, str):
        return value
    text = "".join(" " if ord(ch) < 32 or ord(ch) == 127 else ch for ch in value)
    out = []
    for i, ch in enumerate(text):
        nxt = text[i + 1:i + 2]
        if ch == "|":
            out.append("\\|")
        elif ch == "<" and (nxt.isalpha() or nxt in "/!?"):
            out.append("&lt;")
        else:
            out.append(ch)
    return "".join(out)
