"""Fixtures of the sweep tests."""

import pytest


@pytest.fixture
def dask_scheduler():
    """The address of a local Dask cluster of one worker process (skips without
    ``distributed``)."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        yield cluster.scheduler_address
