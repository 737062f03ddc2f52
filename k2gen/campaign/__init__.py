"""Monte Carlo over the actuator envelope (docs/requirements.md §7): batched runs, Dask, Parquet."""
