"""Stale references in the repository's docs: paths, make targets, CLI options, Python names.

Each ``find_*`` function takes a document's text and returns one line per reference that
names something that does not exist. The rules are narrow on purpose (backticked or fenced
code for targets, options and short names) so that prose never trips them.
"""

from __future__ import annotations

import argparse
import glob
import importlib
import pkgutil
import re
from collections.abc import Iterable
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
#: the documents a user reads: README, the pages of docs/ (not docs/history/, a record of old
#: code by design) and the integrator's guide
DOCS = ("README.md", "docs/*.md", "generated/README.md")
#: top-level folders whose files a doc may name; other paths (out/, build/) are outputs
ROOTS = ("k2gen", "docs", "tests", "c_harness", "templates", "generated", ".ci")

_ROOTS = "|".join(re.escape(r) for r in ROOTS)
_PATH = re.compile(rf"(?<![\w./-])((?:{_ROOTS})/[\w./*<>{{}}-]*)")
_UP = re.compile(r"(?<![\w./-])(\.\./[\w./-]+)")
_LINK = re.compile(r"\]\(([^)\s#]+)(?:#[^)]*)?\)")
_CODE_SPAN = re.compile(r"`([^`\n]+)`")
_FENCE = re.compile(r"^```[^\n]*\n(.*?)^```", re.S | re.M)
_MAKE = re.compile(r"(?:^|[;&|]\s*)make ([A-Za-z][\w.-]*)")
_COMMAND = re.compile(r"(?:^|\s)(?:\S*python3? -m )?k2gen ([a-z][\w-]*)(.*)")
_OPTION = re.compile(r"(?<![\w-])(--[a-z][\w-]*)")
#: an option on its own in a code span: ``--time``, not ``--toggle-collect=...`` (valgrind's)
_BARE_OPTION = re.compile(r"^(--[a-z][\w-]*)(?![\w=-])")
_DOTTED = re.compile(r"\bk2gen(?:\.[A-Za-z_]\w*)+")
_SHORT = re.compile(r"^([a-z_]\w*)\.([A-Za-z_]\w*)$")
#: ``docs/<page>.md §N``, also as a Markdown link: ``[docs/<page>.md](...) §N``
_CITE = re.compile(r"(docs/[\w-]+\.md)(?:\]\([^)\s]*\))? §(\d+(?:\.\d+)?)")
_HEADING = re.compile(r"^#{2,4} (\d+(?:\.\d+)?)\.? ", re.M)
#: ``name.suffix`` in a code span is a file name, not a Python name
_FILE_SUFFIX = re.compile(r"\.(py|md|toml|c|h|json|jinja|txt|csv|mf4|mdf|npz|png|a2l|cdef|ld"
                          r"|parquet|so|elf|sh)$")


def doc_paths(root: Path = REPO) -> list[Path]:
    """Every document checked, sorted."""
    return sorted(p for pattern in DOCS for p in root.glob(pattern))


def code_snippets(text: str) -> list[str]:
    """Inline code spans and the lines of fenced blocks (continued lines joined)."""
    snippets = [m.group(1) for m in _CODE_SPAN.finditer(_FENCE.sub("", text))]
    for block in _FENCE.findall(text):
        snippets += block.replace("\\\n", " ").splitlines()
    return snippets


def _exists(path: str, root: Path) -> bool:
    """Whether ``path`` names something in the tree; a ``<placeholder>`` part ends the
    check and a ``*`` must match at least one file."""
    path = path.rstrip(".,:;)")
    for mark in ("<", "{"):
        if mark in path:
            path = path[:path.index(mark)].rsplit("/", 1)[0]
    if "*" in path:
        return bool(glob.glob(str(root / path)))
    return (root / path).exists()


def find_paths(text: str, doc: Path, root: Path = REPO) -> list[str]:
    """Repository paths and relative Markdown links that do not exist; paths that leave the
    repository (the docs must explain it on their own)."""
    bad = [f"path {p}" for p in dict.fromkeys(_PATH.findall(text)) if not _exists(p, root)]
    for up in dict.fromkeys(_UP.findall(text)):
        target = (doc.parent / up).resolve()
        if not target.is_relative_to(root.resolve()):
            bad.append(f"path outside the repository {up}")
        elif not target.exists():
            bad.append(f"path {up}")
    for target in dict.fromkeys(_LINK.findall(text)):
        if "://" in target or target.startswith("mailto:"):
            continue
        if not (doc.parent / target).exists():
            bad.append(f"link {target}")
    return bad


def make_targets(makefile: Path = REPO / "Makefile") -> set[str]:
    """The targets the Makefile defines."""
    rule = re.compile(r"^([A-Za-z][\w.-]*)\s*:(?!=)", re.M)
    return set(rule.findall(makefile.read_text(encoding="utf-8")))


def find_make_targets(text: str, targets: set[str]) -> list[str]:
    """``make X`` in code that names no target of the Makefile."""
    named = [m.group(1) for s in code_snippets(text) for m in _MAKE.finditer(s.strip())]
    return [f"make target {t}" for t in dict.fromkeys(named) if t not in targets]


def cli_options(parser: argparse.ArgumentParser) -> dict[str, set[str]]:
    """Every subcommand of ``python -m k2gen`` and its long options."""
    subparsers = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {name: {o for a in sub._actions for o in a.option_strings if o.startswith("--")}
            for name, sub in subparsers.choices.items()}


def find_cli(text: str, options: dict[str, set[str]]) -> list[str]:
    """Subcommands and ``--options`` of ``k2gen`` in code that the parser does not know.

    An option after ``k2gen <command>`` must belong to that command; a code span that starts
    with an option (`` `--time` ``) names one of at least one command. Options of other tools
    (``a2ltool --strict``) are not looked at.
    """
    every = set().union(*options.values())
    bad = []
    for snippet in code_snippets(text):
        command = _COMMAND.search(snippet)
        if command:
            name, rest = command.group(1), command.group(2)
            if name not in options:
                bad.append(f"k2gen command {name}")
                continue
            bad += [f"option {o} of k2gen {name}" for o in _OPTION.findall(rest)
                    if o not in options[name]]
        else:
            bare = _BARE_OPTION.match(snippet.strip())
            if bare and bare.group(1) not in every:
                bad.append(f"option {bare.group(1)}")
    return list(dict.fromkeys(bad))


def _resolves(dotted: str) -> bool:
    """Whether ``a.b.c`` is a module, or an attribute chain on the longest module prefix."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for attr in parts[cut:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


def module_basenames() -> dict[str, str]:
    """``basename -> k2gen.x.basename`` for every module whose basename is unique."""
    import k2gen

    seen: dict[str, list[str]] = {}
    for info in pkgutil.walk_packages(k2gen.__path__, "k2gen."):
        seen.setdefault(info.name.rsplit(".", 1)[1], []).append(info.name)
    return {base: names[0] for base, names in seen.items() if len(names) == 1}


def find_python_names(text: str, basenames: dict[str, str]) -> list[str]:
    """``k2gen.x.y`` anywhere, and ``module.name`` in code with a k2gen module's basename,
    that do not resolve."""
    bad = [f"python name {d}" for d in dict.fromkeys(_DOTTED.findall(text)) if not _resolves(d)]
    for snippet in code_snippets(text):
        m = _SHORT.match(snippet.strip())
        if m and m.group(1) in basenames and not _FILE_SUFFIX.search(snippet.strip()):
            full = f"{basenames[m.group(1)]}.{m.group(2)}"
            if not _resolves(full):
                bad.append(f"python name {snippet.strip()}")
    return list(dict.fromkeys(bad))


def sections(page: Path) -> set[str]:
    """The section numbers of a page's headings (``## 7. ...``, ``### 5.1 ...``)."""
    return set(_HEADING.findall(page.read_text(encoding="utf-8")))


def find_cites(text: str, root: Path = REPO) -> list[str]:
    """``docs/<page>.md §N`` where the page has no section N."""
    cites = list(dict.fromkeys(_CITE.findall(text)))
    known = {page: sections(root / page) for page, _ in cites if (root / page).is_file()}
    return [f"cite {page} §{n}" for page, n in cites
            if page not in known or n not in known[page]]


def check_doc(doc: Path, text: str, *, root: Path, targets: set[str],
              options: dict[str, set[str]], basenames: dict[str, str]) -> list[str]:
    """Every stale reference of one document."""
    return [*find_paths(text, doc, root), *find_make_targets(text, targets),
            *find_cli(text, options), *find_python_names(text, basenames),
            *find_cites(text, root)]


def check_files(paths: Iterable[Path], root: Path = REPO) -> dict[str, list[str]]:
    """``{file: problems}`` for every file with a stale reference."""
    from k2gen.cli.parser import make_parser

    targets, options = make_targets(root / "Makefile"), cli_options(make_parser())
    basenames = module_basenames()
    out = {}
    for path in paths:
        problems = check_doc(path, path.read_text(encoding="utf-8"), root=root,
                             targets=targets, options=options, basenames=basenames)
        if problems:
            out[str(path.relative_to(root))] = problems
    return out
