"""Monte Carlo over the actuator envelope (SPEC.md section 7): batched runs, Dask, Parquet."""
