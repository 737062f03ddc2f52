"""``k2gen campaign``: envelope samples x levels x controllers, in chunks, on Dask."""

from __future__ import annotations

import functools
import hashlib
import time
from dataclasses import dataclass, field
from pathlib import Path

from k2gen.actuator.envelope import ENVELOPES, sample_slice
from k2gen.campaign.cluster import dask_client, run_all
from k2gen.campaign.engine import DEFAULT_ENGINE, LEVELS, SOAK_MAX_S, check_engine, run_chunk
from k2gen.campaign.store import RESULTS, chunk_done, chunk_path, merge, run_key, write_chunk
from k2gen.controllers import catalogue, get_spec
from k2gen.errors import K2GenError
from k2gen.native.batch import build_batch
from k2gen.native.build import build_dir_for, controller_sources
from k2gen.native.shipped import shipped_path
from k2gen.sil.suite import Generated, generated_for_model

CHUNK_SAMPLES = 256


@dataclass
class CampaignResult:
    """What a campaign wrote and how long it took.

    ``wall_s``: from the first chunk sent to the last one done, on workers that have loaded
    their controllers; ``total_s``: the whole call (the cluster's start, the build, the
    workers' start-up, the merge); ``worker_peak_rss_mb``: each worker's peak resident
    memory at the end.
    """

    results: Path
    runs: int
    computed_chunks: int
    reused_chunks: int
    wall_s: float
    files: list[Path] = field(default_factory=list)
    total_s: float = 0.0
    worker_peak_rss_mb: dict[str, float] = field(default_factory=dict)


@functools.lru_cache(maxsize=4)
def _bases(model_path: str | None):
    if model_path is None:
        return None
    from k2gen.actuator.model import read_model_file

    model = read_model_file(model_path)
    return {model.name: model}


@functools.lru_cache(maxsize=8)
def _generated(model_path: str | None, prefix: str) -> Generated:
    # the controllers of a model file, generated once per process (a worker elsewhere
    # generates and builds them itself)
    if model_path is None:
        return Generated()
    return generated_for_model(model_path, [catalogue.controller(prefix).float64])[0]


def chunk_job(prefix: str, n_samples: int, seed: int, index: int, chunk_samples: int,
              out_dir: str, model_path: str | None, key: str, envelope: str = "standard",
              engine: str = DEFAULT_ENGINE) -> tuple[str, int, int]:
    """Run and write one chunk (what a Dask worker executes); returns its size.

    The chunk's plants are drawn alone (:func:`k2gen.actuator.envelope.sample_slice`), so a
    worker's memory holds one chunk, whatever the campaign's size.
    """
    start = index * chunk_samples
    part = sample_slice(n_samples, seed, start, min(n_samples, start + chunk_samples),
                        _bases(model_path), envelope)
    rows = run_chunk(prefix, part, LEVELS, _generated(model_path, prefix), engine=engine)
    write_chunk(chunk_path(Path(out_dir), prefix, key, index), rows)
    return prefix, index, len(rows)


def warm_worker(prefixes: list[str], model_path: str | None) -> None:
    """Load (or build, on a worker elsewhere) every controller a campaign's chunks will run."""
    from k2gen.native.batch import BatchController

    for prefix in prefixes:
        gen = _generated(model_path, prefix)
        BatchController(prefix, 1, gen.directory, gen.specs.get(prefix))


def peak_rss_mb() -> float:
    """The peak resident memory of the calling process, MB (Linux: ``ru_maxrss`` in kB)."""
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


#: the packages whose code decides a run's row besides the controller's own C: the plants
#: and the envelope, the engines and the verdict, the criterion and its metrics, the loaders,
#: and the controllers' specs (the batch engine writes their default calibration into every
#: instance)
JUDGING_PACKAGES = ("actuator", "campaign", "controllers", "native", "sil")


def tree_digest(roots: tuple[Path, ...]) -> bytes:
    """SHA-256 of every file under ``roots`` (bytecode caches aside), by path and content.

    Parameters
    ----------
    roots : tuple of Path
        Folders, each of which must exist.

    Returns
    -------
    bytes
        The digest; it changes with any file's name or content under any root.

    Raises
    ------
    FileNotFoundError
        When a root is not a folder (a digest of nothing would never change).

    """
    digest = hashlib.sha256()
    for root in roots:
        if not root.is_dir():
            raise FileNotFoundError(f"no folder {root} to key campaign chunks on")
        for path in sorted(p for p in root.rglob("*")
                           if p.is_file() and "__pycache__" not in p.parts):
            digest.update(f"{root.name}/{path.relative_to(root).as_posix()}|".encode())
            digest.update(path.read_bytes())
    return digest.digest()


def judging_roots() -> tuple[Path, ...]:
    """The folders of :data:`JUDGING_PACKAGES`, then the C plant and batch loop."""
    package = Path(__file__).resolve().parents[1]
    return (*(package / name for name in JUDGING_PACKAGES), shipped_path("c_harness/batch"))


@functools.cache
def judging_code() -> bytes:
    """A digest of the code that plants, runs and judges a campaign's runs.

    :func:`tree_digest` of :func:`judging_roots`: a chunk computed before a change of the
    criterion, a plant or a default calibration is never resumed as today's (the
    controller's C is keyed on its own).
    """
    return tree_digest(judging_roots())


def campaign_key(prefix: str, n_samples: int, seed: int, chunk_samples: int = CHUNK_SAMPLES,
                 model_path: str | None = None, envelope: str = "standard",
                 engine: str = DEFAULT_ENGINE) -> str:
    """The key of ``prefix``'s chunks in this campaign (:func:`k2gen.campaign.store.run_key`)."""
    gen = _generated(model_path, prefix)
    source = b"".join(p.read_bytes() for p in controller_sources(prefix, gen.directory))
    return run_key(source, n_samples, seed, chunk_samples, envelope, engine, judging_code())


def validate(prefixes: list[str], n_samples: int, model_path: str | None,
             soak_s: float = 0.0, envelope: str = "standard",
             engine: str = DEFAULT_ENGINE) -> None:
    """Refuse bad input before any work starts (one error naming the field)."""
    check_engine(engine)
    if isinstance(n_samples, bool) or not isinstance(n_samples, int) or n_samples <= 0:
        raise K2GenError("--samples", "an integer > 0", n_samples)
    if envelope not in ENVELOPES:
        raise K2GenError("--envelope", f"one of {sorted(ENVELOPES)}", envelope)
    if not 0.0 <= soak_s <= SOAK_MAX_S:
        raise K2GenError("--soak-s", f"0 <= duration <= {SOAK_MAX_S:g} s", soak_s)
    for prefix in prefixes:
        get_spec(prefix)
    if model_path is not None:
        _bases(model_path)


def run_campaign(prefixes: list[str], n_samples: int, seed: int, out_dir: Path,
                 scheduler: str | None = None, workers: int | None = None,
                 model_path: str | None = None, chunk_samples: int = CHUNK_SAMPLES,
                 progress: bool = True, soak_s: float = 0.0, envelope: str = "standard",
                 engine: str = DEFAULT_ENGINE) -> CampaignResult:
    """Every controller over ``n_samples`` plants of ``envelope`` x the three levels.

    Chunks already on disk are kept (resume); the merged table goes to
    ``out_dir/results.parquet``. Results do not depend on the workers or the chunking.
    ``engine`` names the code that runs the chunks (:data:`k2gen.campaign.engine.ENGINES`).
    """
    start = time.perf_counter()
    validate(prefixes, n_samples, model_path, soak_s, envelope, engine)
    n_chunks = -(-n_samples // chunk_samples)
    # the cluster first: an unreachable scheduler is refused before any work
    with dask_client(scheduler, workers) as client:
        jobs, reused, paths = [], 0, []
        for prefix in prefixes:
            # once, here: workers of a local cluster then only load it
            gen = _generated(model_path, prefix)
            build_batch(prefix, gen.directory, build_dir_for(gen.directory))
            key = campaign_key(prefix, n_samples, seed, chunk_samples, model_path, envelope,
                               engine)
            for index in range(n_chunks):
                paths.append(chunk_path(out_dir, prefix, key, index))
                if chunk_done(paths[-1]):
                    reused += 1
                else:
                    jobs.append((prefix, n_samples, seed, index, chunk_samples,
                                 str(out_dir), model_path, key, envelope, engine))
        # made once every controller is generated for the valve: a refused one leaves none
        out_dir.mkdir(parents=True, exist_ok=True)
        # every worker loads its controllers before the clock of the chunks starts
        client.run(warm_worker, sorted({job[0] for job in jobs}), model_path)
        t0 = time.perf_counter()
        runs = sum(min(chunk_samples, n_samples - job[3] * chunk_samples) for job in jobs)
        bar = _progress(runs * len(LEVELS), progress)
        run_all(client, chunk_job, jobs, lambda result: bar.update(result[2]))
        bar.close()
        wall = time.perf_counter() - t0
        rss = client.run(peak_rss_mb)
    rows = merge(paths, out_dir / RESULTS)
    return CampaignResult(out_dir / RESULTS, rows, len(jobs), reused, wall, paths,
                          time.perf_counter() - start, rss)


def _progress(total_runs: int, enabled: bool):
    """A progress bar in closed-loop runs, with runs/s."""
    from tqdm import tqdm

    return tqdm(total=total_runs, unit="run", disable=not enabled, desc="campaign",
                smoothing=0.1)
