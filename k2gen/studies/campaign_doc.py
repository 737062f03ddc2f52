"""``make campaign-doc``: docs/campaign.md, today's pass rates of every shipped controller."""

from __future__ import annotations

import shutil
from pathlib import Path

import pyarrow.parquet as pq

from k2gen.campaign.report import plot_maps, summary_markdown
from k2gen.campaign.run import run_campaign
from k2gen.campaign.soak import run_soak, soak_markdown
from k2gen.controllers import catalogue

SHIPPED = catalogue.shipped_names()
SAMPLES = 2000
SEED = 1
SOAK_S = 3600.0


def campaign_markdown(work_dir: Path, img_dir: Path) -> str:
    """Run the campaign (resuming from ``work_dir``) and the soak; the page's text."""
    result = run_campaign(list(SHIPPED), SAMPLES, SEED, work_dir, progress=False)
    table = pq.read_table(result.results)
    maps = plot_maps(table, work_dir)
    img_dir.mkdir(parents=True, exist_ok=True)
    for path in maps:
        shutil.copyfile(path, img_dir / f"campaign_{path.name}")
    text = summary_markdown(table, f"Campaign: every shipped controller, {SAMPLES} envelope "
                            f"plants x 3 levels, seed {SEED}")
    soak = soak_markdown([run_soak(p, SOAK_S, SEED) for p in SHIPPED])
    head = ("Reproduce with `make campaign-doc` (this page and `docs/img/campaign_*.png`; "
            f"`python -m k2gen campaign --controllers {','.join(SHIPPED)} --samples {SAMPLES} "
            f"--seed {SEED} --soak-s {SOAK_S:g}` gives the same tables). The default "
            "calibrations, as shipped. `docs/robustness.md` has the same campaign over "
            "10,000 plants, before and after the valve bank.\n\n")
    pictures = "\n".join(f"![{p.stem}](img/campaign_{p.name})" for p in maps)
    title, rest = text.split("\n", 1)
    return f"{title}\n\n{head}{rest}\n{soak}\n## Maps\n\n{pictures}\n"


def campaign_page(img_dir: Path) -> str:
    """The page, with the campaign's work files in ``out/campaign-doc`` (resumable)."""
    return campaign_markdown(Path("out/campaign-doc"), img_dir)
