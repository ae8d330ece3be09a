"""Design studies: many experiments from one study file, run in parallel on Dask, tabulated and drawn.

The layer above `experiment.py` (beside `cli.py`): a study file (`spec`) holds a base experiment config and
axes; its points are full experiments whose config hash (`store`) makes the sweep incremental; each point is
run by `point` (warm-started from the neighbour `neighbours` picks) on a Dask cluster (`runner`, with a
`progress` bar); the finished points become one `table`, their `pareto` fronts and the `figures`.
docs/studies.md describes the file format and the shipped studies.
"""
