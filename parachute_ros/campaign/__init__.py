"""Evaluation tooling above the core and the bag layer (ROS-free): one bag's offline estimate
(:mod:`.bag_estimate`), drop campaigns over many bags and Monte Carlo studies over seeds on
dask.distributed (:mod:`.runner`, :mod:`.montecarlo`), their manifest, rows, tables and ensemble
statistics. Importing the package loads neither dask nor pyarrow; :mod:`.cluster` and
:mod:`.table` import them when used.
"""
