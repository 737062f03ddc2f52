"""Jinja2 rendering of the templates: strict, LF endings; C escaped (k2gen.codegen.escape)."""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import Any

import jinja2

from k2gen.codegen.escape import c_comment_text
from k2gen.native.shipped import shipped_path

#: the templates whose output is C: every value they print is comment-safe unless Code
C_TEMPLATE_SUFFIXES = (".h.jinja", ".c.jinja", ".cdef.jinja")


def templates_dir() -> Path:
    """Where the templates are: in the package when installed, else the checkout's."""
    return shipped_path("templates")


@cache
def _environment(c_output: bool = False) -> jinja2.Environment:
    return jinja2.Environment(
        finalize=c_comment_text if c_output else None,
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
    c_output = template_name.endswith(C_TEMPLATE_SUFFIXES)
    return _environment(c_output).get_template(template_name).render(**context)
