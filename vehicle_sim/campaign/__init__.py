"""Monte-Carlo campaigns of eval flights on Dask (`vehicle-sim campaign`).

- `spec`: the campaign file and the per-run sampling (run i from the campaign seed and i);
- `task`: what a worker runs, one run with every estimator, back as small rows;
- `engine`: the driver (LocalCluster or a running scheduler, Ctrl-C, resume);
- `results`: ``runs.parquet``; `summary`: ``summary.json``; `plots`: the PNGs;
- `progress`: the progress line; `command`: the CLI; `bench`: the ``--long`` figures.
"""
