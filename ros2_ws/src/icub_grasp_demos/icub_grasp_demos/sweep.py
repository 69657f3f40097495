"""Fan batch-engine trials out: in this process, over a local process pool, or over Dask.

``Runner`` runs ``batch.TrialSpec`` lists and yields ``batch.TrialResult`` as the trials
end: with one worker in this process; with more on ``concurrent.futures``'
ProcessPoolExecutor (one World per worker process, built once by its initializer);
with ``cluster`` on a Dask distributed cluster, either one already running
(``tcp://host:port``, started the way Dask's users do: ``dask scheduler`` and
``dask worker``) or ``local:N``, a LocalCluster of N single-threaded worker processes
bound to 127.0.0.1. Trials are independent, so their order does not matter;
callers sort the results by their key.
"""

from concurrent.futures import as_completed, ProcessPoolExecutor
import multiprocessing
import os

from icub_grasp_demos.batch import init_worker, run_trial, TrialResult


def default_workers() -> int:
    """Every core this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:      # not Linux
        return os.cpu_count() or 1


class Runner:
    """Runs trials with parameters and plans fixed for its life (see the module)."""

    def __init__(self, parameters: dict, plans: dict, workers: int | None = None,
                 cluster: str | None = None):
        self.parameters = parameters
        self.plans = plans
        self.workers = default_workers() if workers is None else max(1, int(workers))
        self.cluster = cluster
        self._pool = None
        self._dask = None
        self._local_cluster = None
        self._payload = None

    def __enter__(self) -> 'Runner':
        """Start the pool or connect to the cluster."""
        if self.cluster:
            from distributed import Client, LocalCluster

            if self.cluster.startswith('local:'):
                self._local_cluster = LocalCluster(
                    n_workers=int(self.cluster.split(':', 1)[1]), threads_per_worker=1,
                    processes=True, host='127.0.0.1', dashboard_address=None)
                self._dask = Client(self._local_cluster)
            else:
                self._dask = Client(self.cluster)
            self._payload = self._dask.scatter((self.parameters, self.plans), broadcast=True)
        elif self.workers > 1:
            self._pool = ProcessPoolExecutor(
                self.workers, mp_context=multiprocessing.get_context('fork'),
                initializer=init_worker, initargs=(self.parameters, self.plans))
        else:
            init_worker(self.parameters, self.plans)
        return self

    def __exit__(self, *exc) -> None:
        """Stop the pool, or disconnect (and stop a local cluster)."""
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
        if self._dask is not None:
            self._dask.close()
        if self._local_cluster is not None:
            self._local_cluster.close()

    @property
    def description(self) -> str:
        """Where the trials run, for logs and benches."""
        if self.cluster:
            return f'dask cluster {self.cluster}'
        return f'{self.workers} local worker' + ('s' if self.workers > 1 else '')

    def run(self, specs):
        """Yield a TrialResult per spec as each trial ends (any order)."""
        specs = list(specs)
        if self._dask is not None:
            from distributed import as_completed as dask_completed

            futures = self._dask.map(_run_with_payload, specs, payload=self._payload,
                                     pure=False)
            for future in dask_completed(futures):
                yield future.result()
        elif self._pool is not None:
            futures = [self._pool.submit(run_trial, spec) for spec in specs]
            for future in as_completed(futures):
                yield future.result()
        else:
            for spec in specs:
                yield run_trial(spec)


def _run_with_payload(spec, payload) -> TrialResult:
    parameters, plans = payload
    return run_trial(spec, parameters, plans)
