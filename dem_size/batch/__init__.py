"""Running studies: the runs of a study file executed in parallel (a local
process pool, or a Dask cluster), their files kept in one results folder, and
the summary table rebuilt from those files."""
