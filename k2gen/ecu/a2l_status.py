"""The status bits in an A2L, read as an MC tool reads them: one MEASUREMENT per bit.

Each bit of ``out.status`` is a MEASUREMENT at the status word's address with ``BIT_MASK`` its
bit; ASAP2 masks the word and shifts the result down by the mask's lowest set bit, so the
value is 0 or 1, and a ``TAB_VERB`` conversion names it (``clear``, ``set``). This module reads
those blocks back from the text, decodes a status word through them, and says what is wrong
with them in an A2L whose addresses were filled from an ELF.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

from k2gen.controllers.spec import StatusBit
from k2gen.errors import K2GenError

_STRING = r'"(?:[^"\\]|\\.)*"'
_MEASUREMENT = re.compile(rf"/begin MEASUREMENT (\S+) {_STRING}\s+(\w+) (\w+)(.*?)"
                          r"/end MEASUREMENT", re.DOTALL)
_METHOD = re.compile(rf"/begin COMPU_METHOD (\S+) {_STRING}\s+TAB_VERB {_STRING} {_STRING}"
                     r"\s+COMPU_TAB_REF (\S+)\s+/end COMPU_METHOD")
_VTAB = re.compile(rf"/begin COMPU_VTAB (\S+) {_STRING} TAB_VERB (\d+)(.*?)/end COMPU_VTAB",
                   re.DOTALL)
_PAIR = re.compile(r'(\d+) "([^"]*)"')
#: what the verbal table must say for each value of a bit
FLAG_WORDS = {0: "clear", 1: "set"}


@dataclass(frozen=True)
class BitMeasurement:
    """One MEASUREMENT of a status bit: its name, mask, address and verbal table."""

    name: str
    mask: int
    address: int
    table: dict[int, str]

    def decode(self, word: int) -> str:
        """What an MC tool shows for the status word ``word``: the table's text."""
        shift = (self.mask & -self.mask).bit_length() - 1
        return self.table[(word & self.mask) >> shift]


def _tables(text: str) -> dict[str, dict[int, str]]:
    """Verbal conversion method -> its table (value -> text)."""
    vtabs = {name: {int(v): t for v, t in _PAIR.findall(body)}
             for name, _, body in _VTAB.findall(text)}
    return {method: vtabs.get(ref, {}) for method, ref in _METHOD.findall(text)}


def _field(body: str, keyword: str) -> int | None:
    m = re.search(rf"^\s*{keyword} (0x[0-9A-Fa-f]+)\s*$", body, re.MULTILINE)
    return None if m is None else int(m.group(1), 16)


def measurements(text: str) -> dict[str, tuple[int | None, int | None, str]]:
    """Every MEASUREMENT by name: (BIT_MASK or None, ECU_ADDRESS, conversion)."""
    return {name: (_field(body, "BIT_MASK"), _field(body, "ECU_ADDRESS"), conversion)
            for name, _, conversion, body in _MEASUREMENT.findall(text)}


def status_bits(text: str, status_name: str) -> list[BitMeasurement]:
    """The bit MEASUREMENTs of the status word ``status_name`` (``<name>.<bit name>``).

    Raises
    ------
    K2GenError
        When a bit MEASUREMENT has no ``BIT_MASK`` of a single bit, no address or no verbal
        conversion.

    """
    return _bits(measurements(text), _tables(text), status_name)


def _bits(found: dict[str, tuple[int | None, int | None, str]],
          tables: dict[str, dict[int, str]], status_name: str) -> list[BitMeasurement]:
    """:func:`status_bits` of the MEASUREMENTs and verbal tables already read."""
    bits = []
    for name, (mask, address, conversion) in found.items():
        if not name.startswith(f"{status_name}."):
            continue
        single_bit = mask is not None and mask > 0 and mask & (mask - 1) == 0
        if not single_bit or address is None or conversion not in tables:
            raise K2GenError(f"MEASUREMENT {name}", "a BIT_MASK of one bit, an ECU_ADDRESS "
                             "and a TAB_VERB conversion", (mask, address, conversion))
        bits.append(BitMeasurement(name, mask, address, tables[conversion]))
    return bits


def status_findings(text: str, status_name: str, spec_bits: Sequence[StatusBit]) -> list[str]:
    """What is wrong with the status bits of an updated A2L (empty: all fine).

    Every bit of ``spec_bits`` must have its MEASUREMENT, masking exactly that bit, at the
    status word's own (filled) address, with the table 0 ``clear``, 1 ``set``; and no other.
    """
    found = measurements(text)
    word = found.get(status_name)
    if word is None or word[1] is None:
        return [f"no MEASUREMENT {status_name} with an address"]
    try:
        by_name = {b.name: b for b in _bits(found, _tables(text), status_name)}
    except K2GenError as err:  # a malformed bit MEASUREMENT is a finding, not a crash
        return [str(err)]
    expected = {b.measurement(status_name): 1 << b.bit for b in spec_bits}
    found = []
    if sorted(by_name) != sorted(expected):
        found.append(f"status bit MEASUREMENTs {sorted(by_name)}, the header's bits are "
                     f"{sorted(expected)}")
    for name, mask in expected.items():
        bit = by_name.get(name)
        if bit is None:
            continue
        if bit.mask != mask or bit.address != word[1] or word[1] == 0:
            found.append(f"{name}: BIT_MASK 0x{bit.mask:X} at 0x{bit.address:X}; the bit is "
                         f"0x{mask:X} of {status_name} at 0x{word[1]:X}")
        if bit.table != FLAG_WORDS:
            found.append(f"{name}: verbal table {bit.table}, not {FLAG_WORDS}")
    return found
