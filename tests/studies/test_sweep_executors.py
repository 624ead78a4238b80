"""The same sweep in this process, on a local process pool and on a Dask LocalCluster: identical results."""

import numpy as np
import pytest

from flutter_ros.model.config import FinConfig
from flutter_ros.studies.sweep import SweepSettings, sweep

SPEEDS = np.linspace(5.0, 95.0, 6)
QUICK = SweepSettings(duration=40.0, dt=0.05)


@pytest.fixture(scope="module")
def serial_results():
    return sweep(FinConfig(), SPEEDS, directions=("independent", "up"), settings=QUICK, workers=1, chunks=2).results


def test_local_pool_matches_in_process(serial_results):
    pooled = sweep(FinConfig(), SPEEDS, directions=("independent", "up"), settings=QUICK, workers=2, chunks=2)
    assert pooled.results == serial_results


def test_dask_local_cluster_matches_local_pool(serial_results):
    distributed = pytest.importorskip("dask.distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None)
    with cluster:
        with distributed.Client(cluster) as client:
            on_dask = sweep(FinConfig(), SPEEDS, directions=("independent", "up"), settings=QUICK, workers=2,
                            chunks=2, client=client)
        via_address = sweep(FinConfig(), SPEEDS[:2], settings=QUICK, chunks=2, scheduler=cluster.scheduler_address)
    assert on_dask.results == serial_results
    assert via_address.results == sweep(FinConfig(), SPEEDS[:2], settings=QUICK, workers=1, chunks=2).results
