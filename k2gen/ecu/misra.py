"""cppcheck's MISRA C:2012 addon over the generated C, against the committed deviations."""

from __future__ import annotations

import fnmatch
import os
import re
import subprocess
import tempfile
import tomllib
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from k2gen.errors import K2GenError
from k2gen.native.build import REPO_ROOT, controller_sources, require_tool
from k2gen.native.shipped import shipped_path

_FINDING = re.compile(r"^(?P<file>[^:]+):(?P<line>\d+):(?P<id>[\w.-]+)$")


@dataclass(frozen=True)
class Finding:
    """One cppcheck finding: file (relative to the repository), line, rule or check id."""

    file: str
    line: int
    rule: str


@dataclass(frozen=True)
class Deviation:
    """A justified exception: a rule, the files it applies to, and why."""

    rule: str
    files: str
    why: str

    def covers(self, f: Finding) -> bool:
        """Whether this deviation justifies the finding."""
        return f.rule == self.rule and fnmatch.fnmatch(f.file, self.files)


def load_deviations(path: Path | None = None) -> list[Deviation]:
    """The committed deviation list (``c_harness/misra_deviations.toml``); each says why."""
    path = path or shipped_path("c_harness/misra_deviations.toml")
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    out = []
    for entry in doc.get("deviation", []):
        if not entry.get("why", "").strip():
            raise K2GenError(f"deviation {entry.get('rule')}", "a justification (why)", entry)
        out.append(Deviation(entry["rule"], entry["files"], entry["why"]))
    return out


def run_cppcheck(sources: list[Path]) -> list[Finding]:
    """Cppcheck with the MISRA addon; every finding (MISRA rules and cppcheck's own)."""
    tool = require_tool("cppcheck", "cppcheck")
    # -j: one file per core, the same findings as one process (today 696 x rule 2.5 and
    # 28 uninitvar), in 103 s instead of 168 s on 2 cores. The build directory: without
    # one cppcheck writes its dump and CTU files for the addon beside each source, into
    # generated/, where a concurrent reader (the golden test, the codegen check) sees them
    # and an interrupted run leaves them; a fresh one per run keeps no cache of an earlier
    # run (the same findings)
    with tempfile.TemporaryDirectory(prefix="k2gen-cppcheck-") as build_dir:
        cmd = [tool, "--addon=misra", "--std=c99", "--enable=style", "--quiet",
               "-j", str(os.cpu_count() or 1), f"--cppcheck-build-dir={build_dir}",
               "--template={file}:{line}:{id}", *map(str, sources)]
        res = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO_ROOT)
    findings = []
    for line in res.stderr.splitlines():
        m = _FINDING.match(line.strip())
        if m:
            rel = Path(m["file"]).resolve().relative_to(REPO_ROOT).as_posix()
            findings.append(Finding(rel, int(m["line"]), m["id"].replace("misra-c2012-", "")))
    return findings


@dataclass(frozen=True)
class MisraResult:
    """Per-rule counts, and the findings no deviation covers."""

    counts: dict[str, int]
    undeviated: list[Finding]
    deviations: list[Deviation]


def check_misra(prefixes: list[str]) -> MisraResult:
    """Run cppcheck over every generated controller and sort out the findings."""
    sources = [src for p in prefixes for src in controller_sources(p)]
    findings = run_cppcheck(sources)
    deviations = load_deviations()
    undeviated = [f for f in findings if not any(d.covers(f) for d in deviations)]
    counts = dict(sorted(Counter(f.rule for f in findings).items()))
    return MisraResult(counts, undeviated, deviations)
