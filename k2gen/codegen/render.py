"""Jinja2 rendering of the templates: strict, no autoescape, LF endings."""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import Any

import jinja2


def templates_dir() -> Path:
    """Where the templates are: beside the package when installed, else the checkout's."""
    installed = Path(__file__).resolve().parent.parent / "templates"
    if installed.is_dir():
        return installed
    return Path(__file__).resolve().parents[2] / "templates"


@cache
def _environment() -> jinja2.Environment:
    return jinja2.Environment(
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
    return _environment().get_template(template_name).render(**context)
