"""``drivetune.Client``: a running drivetune service, with its studies as :class:`TuneResult`.

The HTTP client of ``drivetune study`` (:class:`drivetune.client.ApiClient`: every route, problem
details raised as :class:`~drivetune.client.ApiError`) plus what a notebook wants of it: submit a
study and wait for it, and read a finished study as the same result object :func:`drivetune.tune`
returns, so results from the service and from this process compare alike.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from drivetune.client import ApiClient, ApiError
from drivetune.public.problem import ProblemLike, as_problem
from drivetune.public.tuning import TunedRun, TuneResult, study_request

__all__ = ["ApiError", "Client"]

#: Study statuses after which nothing changes.
_FINISHED = frozenset({"succeeded", "failed", "cancelled"})


class Client(ApiClient):
    """A drivetune service at ``base_url`` (e.g. ``http://127.0.0.1:8000``).

    Parameters
    ----------
    base_url : str
        The service's address.
    token : str, optional
        Bearer token for writes, when the server has ``DRIVETUNE_API_TOKEN``.
    timeout : float
        Seconds per request.

    Examples
    --------
    >>> import drivetune
    >>> with drivetune.Client("http://127.0.0.1:8000") as service:  # doctest: +SKIP
    ...     result = service.tune({"structure": 1}, runs=12, budget=1000)
    """

    def tune(
        self,
        problem: ProblemLike,
        optimizer: str = "auto",
        runs: int = 12,
        budget: int = 1000,
        seed: int = 0,
        *,
        config: Mapping[str, Any] | None = None,
        name: str | None = None,
    ) -> TuneResult:
        """Submit a study, wait until its workers finish it, and return its result.

        The arguments are :func:`drivetune.tune`'s; the same seed gives the same numbers.

        Raises
        ------
        ApiError
            When the service refuses the study (its problem details name the field) or the
            study does not succeed.
        """
        study_id = self.submit_study(
            problem, optimizer, runs, budget, seed, config=config, name=name
        )
        self.wait(study_id)
        return self.result(study_id)

    def submit_study(
        self,
        problem: ProblemLike,
        optimizer: str = "auto",
        runs: int = 12,
        budget: int = 1000,
        seed: int = 0,
        *,
        config: Mapping[str, Any] | None = None,
        name: str | None = None,
    ) -> int:
        """Submit a study (``POST /api/v1/studies``) and return its id without waiting."""
        spec = study_request(as_problem(problem), optimizer, runs, budget, seed, config)
        if name is not None:
            spec["name"] = name
        study_id: int = self.submit(spec)["id"]
        return study_id

    def wait(self, study_id: int) -> dict[str, Any]:
        """Follow a study's event stream until it ends; return the study resource."""
        study: dict[str, Any] = self.study(study_id)
        if study["status"] not in _FINISHED:
            for _ in self.events(study_id):
                pass
            study = self.study(study_id)
        return study

    def result(self, study_id: int) -> TuneResult:
        """A finished study as a :class:`TuneResult` (its runs, their histories, the summary).

        Raises
        ------
        ApiError
            When the study has not succeeded.
        """
        study = self.study(study_id)
        if study["status"] != "succeeded":
            raise ApiError(f"study {study_id} is {study['status']}, not succeeded")
        runs = []
        for run in self.runs(study_id):
            history = self.get(f"/runs/{run['id']}")["history"]
            runs.append(
                TunedRun(
                    index=run["index"],
                    seed=run["seed"],
                    gains=dict(run["gains"]),
                    J=run["J"],
                    nfev=run["nfev"],
                    nit=run["nit"] or 0,
                    history=tuple((h["iteration"], h["nfev"], h["best_f"]) for h in history),
                    stable=run["stable"],
                    metrics=dict(run["metrics"] or {}),
                    hypervolume=run["hypervolume"],
                )
            )
        return TuneResult(
            problem=as_problem(study["spec"]["problem"]),
            optimizer=study["optimizer"],
            runs=tuple(runs),
            summary=dict(study["summary"]),
            budget=study["max_evals"],
            seed=study["seed"],
            study_id=study_id,
        )
