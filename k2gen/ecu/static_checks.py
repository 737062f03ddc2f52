"""Static checks of the cross-compiled objects: symbols, call graph, stack, size."""

from __future__ import annotations

import re
import subprocess
from dataclasses import dataclass
from pathlib import Path

from k2gen.native.build import require_tool

#: undefined symbols a controller may use: the libm functions CasADi's min/max/abs/sqrt call
ALLOWED_EXTERNALS = frozenset({"fmin", "fmax", "fabs", "sqrt", "exp", "fminf", "fmaxf",
                               "fabsf", "sqrtf", "expf"})
#: allocation, I/O and process control: none of it belongs in a 1 ms task
FORBIDDEN = re.compile(r"^(malloc|calloc|realloc|free|printf|fprintf|sprintf|snprintf|puts|"
                       r"putchar|fputs|fwrite|fopen|exit|abort|_sbrk|__errno)$")
WRITABLE_KINDS = set("BbDdCcGgSsVv")


@dataclass(frozen=True)
class Symbol:
    """One line of ``nm``: kind letter and name."""

    kind: str
    name: str


def symbols(obj: Path, nm: str = "arm-none-eabi-nm") -> list[Symbol]:
    """The symbols of an object file."""
    tool = require_tool(nm, "binutils-arm-none-eabi" if nm.startswith("arm") else "binutils")
    out = subprocess.run([tool, str(obj)], check=True, capture_output=True, text=True).stdout
    return [Symbol(parts[-2], parts[-1]) for parts in (line.split() for line in out.splitlines())
            if len(parts) >= 2]


def symbol_findings(prefix: str, real: str, syms: list[Symbol]) -> list[str]:
    """Everything wrong with the symbols of a controller's objects, in words (empty: all fine).

    An object's undefined symbol that another of them defines (``<prefix>_calib_default``,
    in ``<prefix>_calib.o``) is theirs, not an external.
    """
    findings = []
    defined = {s.name for s in syms if s.kind in "TDR"}
    for s in syms:
        if s.kind in WRITABLE_KINDS:
            findings.append(f"writable global {s.name} ({s.kind})")
        if s.kind in "TDRB" and not s.name.startswith(prefix):
            findings.append(f"exported symbol {s.name} lacks the prefix {prefix}")
        if s.kind == "U" and s.name not in defined:
            if FORBIDDEN.match(s.name):
                findings.append(f"calls {s.name}")
            elif real == "float" and s.name.startswith("__aeabi_d"):
                findings.append(f"double-precision helper {s.name} in a float32 build")
            elif s.name not in ALLOWED_EXTERNALS and not s.name.startswith("__aeabi_"):
                findings.append(f"unexpected external {s.name}")
    return findings


@dataclass(frozen=True)
class CallGraph:
    """Functions with their own stack frame (bytes) and the calls between them."""

    frames: dict[str, int]
    calls: dict[str, set[str]]

    def cycles(self) -> list[list[str]]:
        """Every call cycle (recursion), as a list of function names; empty when none."""
        found, state = [], {}

        def visit(fn: str, path: list[str]) -> None:
            state[fn] = 1
            for callee in sorted(self.calls.get(fn, ())):
                if state.get(callee) == 1:
                    found.append([*path[path.index(callee):], callee])
                elif callee not in state:
                    visit(callee, [*path, callee])
            state[fn] = 2

        for fn in sorted(self.frames):
            if fn not in state:
                visit(fn, [fn])
        return found

    def worst_stack(self, root: str) -> tuple[int, list[str]]:
        """Deepest stack from ``root`` (own frames only) and the external leaves reached."""
        externals: set[str] = set()

        def depth(fn: str) -> int:
            if fn not in self.frames:
                externals.add(fn)
                return 0
            return self.frames[fn] + max((depth(c) for c in self.calls.get(fn, ())), default=0)

        return depth(root), sorted(externals)


_NODE = re.compile(r'node: \{ title: "([^"]+)" label: "[^"]*\\n(\d+) bytes \((static|dynamic)')
_EDGE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')


def call_graph(ci_file: Path) -> CallGraph:
    """Parse GCC's ``-fcallgraph-info=su`` output."""
    text = ci_file.read_text()
    frames = {name: int(size) for name, size, _ in _NODE.findall(text)}
    calls: dict[str, set[str]] = {}
    for src, dst in _EDGE.findall(text):
        calls.setdefault(src, set()).add(dst)
    return CallGraph(frames, calls)


def code_size(obj: Path) -> dict[str, int]:
    """``text``, ``data`` and ``bss`` bytes of an object (arm-none-eabi-size, Berkeley)."""
    tool = require_tool("arm-none-eabi-size", "binutils-arm-none-eabi")
    out = subprocess.run([tool, str(obj)], check=True, capture_output=True, text=True).stdout
    text, data, bss = (int(v) for v in out.splitlines()[1].split()[:3])
    return {"text": text, "data": data, "bss": bss}
