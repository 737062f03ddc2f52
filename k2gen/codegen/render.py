"""Jinja2 rendering of the templates: strict, LF endings; C escaped (k2gen.codegen.escape)."""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import Any

import jinja2

from k2gen.codegen.escape import a2l_text, c_comment_text, markdown_text
from k2gen.native.shipped import shipped_path

#: the templates whose output is C: every value they print is comment-safe unless Code
C_TEMPLATE_SUFFIXES = (".h.jinja", ".c.jinja", ".cdef.jinja")
#: how the values of each kind of template are escaped (k2gen.codegen.escape)
FINALIZE = {"c": c_comment_text, "a2l": a2l_text, "md": markdown_text}


def _language(template_name: str) -> str | None:
    if template_name.endswith(C_TEMPLATE_SUFFIXES):
        return "c"
    if template_name.endswith(".a2l.jinja"):
        return "a2l"
    return "md" if template_name.endswith(".md.jinja") else None


def templates_dir() -> Path:
    """Where the templates are: in the package when installed, else the checkout's."""
    return shipped_path("templates")


@cache
def _environment(language: str | None = None) -> jinja2.Environment:
    return jinja2.Environment(
        finalize=FINALIZE.get(language) if language else None,
        loader=jinja2.FileSystemLoader(str(templates_dir())),
        undefined=jinja2.StrictUndefined,
        autoescape=False,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        newline_sequence="\n",
    )


def render(template_name: str, context: dict[str, Any]) -> str:
    """Render ``templates/<template_name>`` with ``context``.

    Raises
    ------
    jinja2.UndefinedError
        When the template asks for a name the context does not have.

    """
    return _environment(_language(template_name)).get_template(template_name).render(**context)
