"""Experiments on top: the catalog, jobs, executors, statistics, typed
results and their outputs, and transfer."""
