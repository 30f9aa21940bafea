"""The Ray backend of a sweep: each cell is a Ray task on a local Ray or an existing cluster (`--ray ADDRESS`).

Ray is an optional extra and is imported only here. Results are identical to the process pool's, because a cell
carries all its seeds. A task whose worker dies is retried by Ray (`max_retries`); cluster nodes need the same
chainenv version installed, which every row checks (a worker on other code gives a failed row).
"""

from __future__ import annotations

from typing import Any

from evaluation.sweep import Batch, Cell, Outcome, SweepError, code_version, execute_unit

TASK_RETRIES = 3


class RayBackend:
    """Submits cells as Ray tasks, one CPU each; starts a local Ray when no address is given."""

    def __init__(self, address: str | None = None, workers: int | None = None) -> None:
        try:
            import ray
        except ImportError as error:
            raise SweepError("--ray needs Ray, which is not installed: pip install 'chainenv[ray]'") from error
        self._ray = ray
        self._started = not ray.is_initialized()
        if self._started:
            try:
                ray.init(address=address, num_cpus=workers if address is None else None, include_dashboard=False,
                         log_to_driver=False)
            except (ConnectionError, ValueError) as error:  # no cluster at the address, or a malformed one
                where = "a local Ray" if address is None else f"the Ray cluster at {address!r}"
                raise SweepError(f"--ray: cannot start or reach {where}: {str(error).splitlines()[0]}") from error
        self.capacity = 2 * max(1, int(ray.cluster_resources().get("CPU", 1)))
        self._task = ray.remote(num_cpus=1, max_retries=TASK_RETRIES)(execute_unit)

    def submit(self, unit: Cell | Batch) -> Any:
        return self._task.remote(unit)

    def wait(self, handles: list[Any]) -> list[tuple[Any, Outcome | list[Outcome]]]:
        ready, _ = self._ray.wait(handles, num_returns=1)
        rest = [h for h in handles if h not in ready]
        more = self._ray.wait(rest, num_returns=len(rest), timeout=0)[0] if rest else []
        outcomes = []
        for handle in ready + more:
            try:
                outcomes.append((handle, self._ray.get(handle)))
            except self._ray.exceptions.RayError as error:
                outcomes.append((handle, Outcome(None, f"Ray task failed: {error}", 0.0, code_version())))
        return outcomes

    def close(self) -> None:
        if self._started:
            self._ray.shutdown()
