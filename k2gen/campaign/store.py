"""Campaign results on disk: one Parquet file per chunk (pyarrow), merged at the end.

A chunk is written to a temporary name and renamed, so a file that exists is complete: an
interrupted campaign resumes by skipping the chunks already on disk, and never computes a
finished run twice or loses one.
"""

from __future__ import annotations

import os
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

CHUNK_DIR = "chunks"
RESULTS = "results.parquet"


def chunk_path(out_dir: Path, prefix: str, index: int) -> Path:
    """Where chunk ``index`` of ``prefix`` lives."""
    return out_dir / CHUNK_DIR / f"{prefix}_{index:05d}.parquet"


def write_chunk(path: Path, rows: list[dict]) -> Path:
    """Write ``rows`` atomically (temporary file, then rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    pq.write_table(pa.Table.from_pylist(rows), tmp)
    os.replace(tmp, path)
    return path


def merge(paths: list[Path], out: Path) -> pa.Table:
    """All chunks, in chunk order, as one table written to ``out``."""
    table = pa.concat_tables([pq.read_table(p) for p in sorted(paths)])
    table = table.sort_by([("controller", "ascending"), ("sample", "ascending"),
                           ("level_pct", "ascending")])
    pq.write_table(table, out)
    return table
