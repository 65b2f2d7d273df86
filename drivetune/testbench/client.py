"""The bench client: runs a bench study's trials on the simulated bench, over HTTP.

The loop a bench PC runs (``drivetune testbench``)::

    suggest → fetch the trial's controller (the Python export) → run the experiment → result

until the study answers ``{"trial": null, "done": true}``. While the service has nothing to
offer yet (another client's trial is out) it waits and asks again. A trial the bench cannot run
is reported with ``fail``, so the service offers it again. The client talks to the service only
through its HTTP API (httpx) and imports nothing of the engine, the jobs or the service: what it
checks, it checks as a second implementation.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import httpx
import numpy as np

from drivetune.testbench.controller import load_controller
from drivetune.testbench.drive import BenchDrive, TestbenchError
from drivetune.testbench.experiment import Experiment
from drivetune.testbench.simulate import Recording, run_experiment

log = logging.getLogger(__name__)

API_PREFIX = "/api/v1"


class BenchClientError(Exception):
    """The service refused a request of the bench client (its problem's detail), or is down."""


@dataclass(frozen=True)
class TrialDone:
    """One trial the client ran and reported."""

    trial_id: int
    kind: str
    J: float | None
    status: str
    recording: Recording


class BenchClient:
    """A bench study's client on one bench.

    Parameters
    ----------
    server
        The service's base URL, e.g. ``http://127.0.0.1:8000``.
    study_id, token
        The bench study and its bench token.
    drive
        The simulated bench.
    client_id
        This bench's identity in the study's leases.
    seed
        Seeds the measurement noise: trial ``k`` of this client draws from
        ``default_rng([seed, trial_id])``, so a trial run twice records the same traces.
    timeout
        Seconds per HTTP request.
    """

    def __init__(
        self,
        server: str,
        study_id: int,
        token: str,
        drive: BenchDrive,
        *,
        client_id: str = "testbench",
        seed: int = 0,
        timeout: float = 120.0,
        transport: httpx.BaseTransport | None = None,
    ) -> None:
        self.study_id = study_id
        self.drive = drive
        self.client_id = client_id
        self.seed = seed
        self._http = httpx.Client(
            base_url=server.rstrip("/"),
            headers={"Authorization": f"Bearer {token}"},
            timeout=timeout,
            transport=transport,
        )

    def __enter__(self) -> BenchClient:
        return self

    def __exit__(self, *_exc: object) -> None:
        self._http.close()

    def _call(self, method: str, path: str, **kwargs: Any) -> httpx.Response:
        url = f"{API_PREFIX}/bench-studies/{self.study_id}{path}"
        try:
            response = self._http.request(method, url, **kwargs)
        except httpx.HTTPError as exc:
            raise BenchClientError(f"cannot reach {self._http.base_url}: {exc}") from None
        if response.is_success:
            return response
        try:
            detail = response.json().get("detail")
        except ValueError:
            detail = response.reason_phrase
        raise BenchClientError(f"{response.status_code}: {detail}")

    def suggest(self) -> dict[str, Any]:
        """The service's answer to ``suggest``."""
        result: dict[str, Any] = self._call(
            "POST", "/suggest", json={"client_id": self.client_id}
        ).json()
        return result

    def controller_source(self, trial_id: int) -> str:
        """The trial's controller, as ``drivetune export --format python`` writes it."""
        return self._call("GET", f"/trials/{trial_id}/controller").text

    def report(self, trial_id: int, recording: Recording) -> dict[str, Any]:
        """Send the recorded traces; the service's view of the trial."""
        body = {"client_id": self.client_id, **recording.traces()}
        result: dict[str, Any] = self._call("POST", f"/trials/{trial_id}/result", json=body).json()
        return result

    def fail(self, trial_id: int, error: str) -> None:
        """Give the trial back: the bench could not run it."""
        self._call(
            "POST", f"/trials/{trial_id}/fail", json={"client_id": self.client_id, "error": error}
        )

    def run_trial(self, trial: dict[str, Any]) -> Recording:
        """Run one offered trial on the bench (no report)."""
        controller = load_controller(self.controller_source(int(trial["id"])))
        experiment = Experiment.from_dict(trial["experiment"])
        rng = np.random.default_rng([self.seed, int(trial["id"])])
        return run_experiment(self.drive, controller, experiment, rng=rng)

    def run(
        self,
        *,
        poll_seconds: float = 1.0,
        progress: Callable[[str], None] | None = None,
        max_trials: int | None = None,
    ) -> list[TrialDone]:
        """Run trials until the study is done (or ``max_trials`` were run); return them."""
        say = progress or (lambda line: log.info("%s", line))
        done: list[TrialDone] = []
        while max_trials is None or len(done) < max_trials:
            answer = self.suggest()
            trial = answer.get("trial")
            if trial is None:
                if answer.get("done"):
                    say(f"study {self.study_id} done: {answer.get('reason')}")
                    return done
                say(f"nothing to run yet ({answer.get('reason')}); asking again")
                time.sleep(poll_seconds)
                continue
            say(
                f"trial {trial['id']} ({trial['kind']}): gains {trial['gains']}, "
                f"predicted J {trial['predicted']['J']:.6g}"
            )
            try:
                recording = self.run_trial(trial)
            except TestbenchError as exc:
                self.fail(int(trial["id"]), str(exc))
                say(f"trial {trial['id']} failed on the bench: {exc}")
                continue
            view = self.report(int(trial["id"]), recording)
            measured = view.get("measured") or {}
            J = measured.get("J")
            say(
                f"trial {trial['id']} {view['status']}: measured J "
                f"{J:.6g}"
                + (f" ({'; '.join(measured['violations'])})" if measured.get("unsafe") else "")
            )
            done.append(TrialDone(int(trial["id"]), trial["kind"], J, view["status"], recording))
        return done
