"""Campaign results on disk: one Parquet file per chunk (pyarrow), merged at the end.

A chunk is written to a temporary name and renamed, so a file that exists is complete: an
interrupted campaign resumes by skipping the chunks already on disk, and never computes a
finished run twice or loses one. A chunk's name carries a key of what produced it (the
controller's generated C, the samples, the seed, the chunking, the envelope), so a changed
controller or another campaign in the same folder never picks up results that are not its
own.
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
            envelope: str = "standard") -> str:
    """A short key of what a campaign's chunks of one controller depend on.

    The standard envelope's keys are what they were before there was another envelope.
    """
    digest = hashlib.sha256(source_c)
    digest.update(f"|{n_samples}|{seed}|{chunk_samples}".encode())
    if envelope != "standard":
        digest.update(f"|{envelope}".encode())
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


def merge(paths: list[Path], out: Path) -> pa.Table:
    """All chunks, in chunk order, as one table written to ``out``."""
    table = pa.concat_tables([pq.read_table(p) for p in sorted(paths)])
    table = table.sort_by([("controller", "ascending"), ("sample", "ascending"),
                           ("level_pct", "ascending")])
    pq.write_table(table, out)
    return table
