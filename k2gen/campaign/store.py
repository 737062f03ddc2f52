"""Campaign results on disk: one Parquet file per chunk (pyarrow), merged at the end.

A chunk is written to a temporary name and renamed, so a file that exists is complete: an
interrupted campaign resumes by skipping the chunks already on disk, and never computes a
finished run twice or loses one. A chunk's name carries a key of what produced it (the
controller's generated C, the code that plants, runs and judges it, the samples, the seed,
the chunking, the envelope), so a changed controller, plant or criterion, or another campaign
in the same folder, never picks up results that are not its own.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

CHUNK_DIR = "chunks"
RESULTS = "results.parquet"


def run_key(source_c: bytes, n_samples: int, seed: int, chunk_samples: int,
            envelope: str, engine: str, judging: bytes) -> str:
    """A short key of what a campaign's chunks of one controller depend on.

    ``source_c`` is the controller's generated C, ``judging`` a digest of the code that plants,
    runs and judges (:func:`k2gen.campaign.run.judging_code`). The draw of the envelope is
    versioned (``draw 2``: the counter-based hypercube), so chunks of an older draw left in a
    folder are never resumed as this one's.
    """
    digest = hashlib.sha256(source_c)
    digest.update(judging)
    digest.update(f"|{n_samples}|{seed}|{chunk_samples}|draw 2|{envelope}|{engine}".encode())
    return digest.hexdigest()[:12]


def chunk_path(out_dir: Path, prefix: str, key: str, index: int) -> Path:
    """Where chunk ``index`` of ``prefix`` lives, for the campaign ``key`` (:func:`run_key`)."""
    return out_dir / CHUNK_DIR / f"{prefix}_{key}_{index:05d}.parquet"


def write_chunk(path: Path, rows: list[dict]) -> Path:
    """Write ``rows`` atomically (temporary file, then rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    pq.write_table(pa.Table.from_pylist(rows), tmp)
    os.replace(tmp, path)
    return path


def chunk_done(path: Path) -> bool:
    """Whether the chunk at ``path`` is on disk and reads as Parquet.

    Chunks are written whole (:func:`write_chunk`); one damaged since (a copy cut short, a
    disk error) is computed again rather than failing the merge.
    """
    if not path.is_file():
        return False
    try:
        pq.read_metadata(path)
    except (OSError, pa.ArrowException):
        return False
    return True


def _chunk_order(path: Path) -> tuple[str, int]:
    # <prefix>_<key>_<index>: the key and the index have no underscore, the prefix may
    prefix, _, index = path.stem.rsplit("_", 2)
    return prefix, int(index)


def merge(paths: list[Path], out: Path) -> int:
    """All chunks, by controller, sample and level, written to ``out``; returns the rows.

    Streamed: one chunk in memory at a time (a chunk holds consecutive samples of one
    controller, so ordering the chunks and sorting each gives the whole table's order).
    """
    rows, writer = 0, None
    try:
        for path in sorted(paths, key=_chunk_order):
            table = pq.read_table(path).sort_by([("sample", "ascending"),
                                                 ("level_pct", "ascending")])
            if writer is None:
                writer = pq.ParquetWriter(out, table.schema)
            writer.write_table(table.cast(writer.schema))
            rows += table.num_rows
    finally:
        if writer is not None:
            writer.close()
    return rows
