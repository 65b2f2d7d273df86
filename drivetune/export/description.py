"""What a drive's processor must run: the discrete controller and observer of one gain set.

:func:`describe_controller` asks the engine for every coefficient — the unified controller
(:func:`drivetune.engine.simulation.controller_coefficients`: eqs. 2-3, Structure 3's lag
``a = exp(−Ts/td)`` or transport delay ``round(td/Ts)`` samples) and the discrete observer
(:func:`drivetune.engine.discretize.discrete_observer`: eqs. 17-22, exact ZOH or forward Euler)
— so the export cannot drift from the loop the gains were tuned in. The renderers
(:mod:`.render_json`, :mod:`.render_c`, :mod:`.render_python`) only print what is here.

The per-sample order of operations is MODEL.md section 4 as the engine's kernel runs it:

1. read the measured motor speed ``w1m`` and the reference ``wr`` at ``t_k``;
2. take ``ṁs``, ``m̈s`` from the observer state (m̂s′, m̂s″ as predicted at the previous sample);
3. form ``z`` = F(ṁs) (Structure 2: ``ṁs``; Structure 3: the lag or the delay line);
4. ``y = w1m + k7·z``; ``me ← clamp(me + Ts·(ki·(wr − y) − k1·ṁs − k4·m̈s) − kp·(y − y_prev))``,
   ``y_prev ← y``; apply ``me`` (held until the next sample);
5. step the observer with ``me`` and ``w1m``: ``x̂ ← Φo·x̂ + Γo·[me, w1m]``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

import drivetune
from drivetune.engine.discretize import discrete_observer
from drivetune.engine.parameters import GAIN_NAMES, Observer, ObserverDiscretisation, check_range
from drivetune.errors import FieldError
from drivetune.export.errors import ExportError

if TYPE_CHECKING:
    from drivetune.engine.problem import Problem

#: How Structure 3's F(s) — and Structure 2's direct path — forms the signal ``z`` fed through k7.
Feedback = Literal["none", "direct", "lag", "transport"]

CITATION = (
    "Kahsay, A.H.; Derugo, P.; Shikata, K.; Katsura, S.; Szabat, K. Robust Control of an "
    "Electrical Drive with a Flexible Joint Using PI Controllers Based on Torsional Torque "
    "Derivative Feedback. Energies 2026, 19(1), 32. https://doi.org/10.3390/en19010032"
)

#: A transport delay longer than this many samples is refused (the ring buffer is static RAM).
MAX_DELAY_STEPS = 1_000_000

#: How the PI is discretised (MODEL.md section 4, the engine's kernel): the velocity form
#: ``me(k) = me(k-1) + Ts*ki*e(k) - kp*(y(k) - y(k-1))``, i.e. the integrator by backward Euler
#: (``1/s -> Ts*z/(z - 1)``) and the proportional path exactly.
PI_DISCRETISATION = "backward_euler_velocity_form"
PI_DISCRETISATION_TEXT = (
    "velocity form, integrator by backward Euler: me(k) = clamp(me(k-1) + Ts*ki*e(k) "
    "- kp*(y(k) - y(k-1)))"
)


@dataclass(frozen=True)
class StateVariable:
    """One entry of the controller's state vector (all start at ``initial``)."""

    name: str
    symbol: str
    unit: str
    size: int
    initial: float
    meaning: str


@dataclass(frozen=True)
class ObserverCoefficients:
    """The discrete fourth-order integral disturbance observer (eqs. 17-22).

    State ``[ŵ1, m̂s, m̂s′, m̂s″]``, inputs ``[me, w1 measured]``:
    ``x̂(k+1) = phi·x̂(k) + gamma·[me(k), w1m(k)]``.
    """

    xi: float
    omega: float
    discretisation: ObserverDiscretisation
    T1: float
    q: tuple[float, float, float, float]
    phi: tuple[tuple[float, ...], ...]
    gamma: tuple[tuple[float, ...], ...]


UNSTABLE_WARNING = (
    "these gains are flagged unstable on the problem they were tuned on (the loop diverged, "
    "the torque was still at its limit at the end of the horizon, or the unsaturated loop "
    "grows): do not deploy this controller"
)
"""Exported anyway, with this warning in every file and on the CLI's stderr (issue 27: an
unstable run used to export as C/JSON/Python without a word). Refusing would hide the
coefficients from the user studying why the run is unstable; the warning cannot be missed."""


def rate_warning(Ts: float, tuned_Ts: float, checked: bool = True) -> str:
    """The warning for gains stable at the sample time they were tuned at but unstable at the
    export's ``Ts`` (the linearised loop's spectral radius at that rate is at least 1), or,
    with ``checked=False``, not analysed there (a loop of too many states)."""
    if not checked:
        from drivetune.engine.linear import MAX_LOOP_STATES  # numba: imported when first used

        return (
            f"these gains, tuned at Ts = {tuned_Ts:g} s, were not checked at this export's "
            f"Ts = {Ts:g} s (the loop at that rate has more than {MAX_LOOP_STATES} states to "
            "analyse): check the controller at this rate before deploying it"
        )
    return (
        f"these gains, tuned at Ts = {tuned_Ts:g} s, are unstable at this export's Ts = "
        f"{Ts:g} s (the linearised loop sampled at that rate grows): do not deploy this "
        "controller at this rate"
    )


@dataclass(frozen=True)
class ControllerDescription:
    """Everything an implementation of one tuned controller needs (see the module docstring).

    ``kp, ki, k1, k4, k7`` are the unified coefficients of the velocity-form law (Structure 1:
    ``k7 = 0``; Structures 2 and 3: ``k4 = 0``); ``feedback`` says how ``z`` is formed.
    ``problem_json`` is the canonical problem the gains were tuned on; ``tuned_Ts`` its sample
    time, which may differ from ``Ts`` when the export was asked for another drive rate.
    """

    structure: int
    gains: tuple[tuple[str, float], ...]
    Ts: float
    kp: float
    ki: float
    k1: float
    k4: float
    k7: float
    feedback: Feedback
    lag_coefficient: float | None
    delay_steps: int | None
    torque_limit: float
    observer: ObserverCoefficients
    state: tuple[StateVariable, ...]
    operations: tuple[str, ...]
    problem_json: str
    problem_hash: str
    tuned_Ts: float
    source: tuple[tuple[str, str], ...]
    stable: bool
    stable_at_Ts: bool | None = True
    """Stable at ``Ts`` when it differs from ``tuned_Ts`` (None: not analysed there)."""
    version: str = drivetune.__version__
    citation: str = CITATION

    @property
    def warning(self) -> str | None:
        """What every rendering and the CLI say about gains flagged unstable where they were
        tuned, or at the export's sample time; None if stable at both."""
        if not self.stable:
            return UNSTABLE_WARNING
        if self.stable_at_Ts is True:
            return None
        return rate_warning(self.Ts, self.tuned_Ts, checked=self.stable_at_Ts is not None)

    @property
    def gain_dict(self) -> dict[str, float]:
        """The tuned gains by name, in the structure's order."""
        return dict(self.gains)

    @property
    def problem(self) -> Problem:
        """The problem the gains were tuned on."""
        from drivetune.engine.problem import Problem

        return Problem.from_dict(json.loads(self.problem_json))

    @property
    def integral_time(self) -> float | None:
        """The PI's integral time ``Tn = kp/ki`` in s (``None`` when ``ki = 0``: no integral
        action), the form industrial drives take a PI in."""
        return None if self.ki == 0.0 else self.kp / self.ki

    @property
    def delay_length(self) -> int:
        """Slots of the transport-delay ring buffer (``delay_steps + 1``; 0 without a delay)."""
        return 0 if self.delay_steps is None else self.delay_steps + 1


def _checked_inputs(
    structure: int,
    gains: Mapping[str, float],
    problem: Problem | None,
    Ts: float | None,
    observer: ObserverDiscretisation | None,
) -> tuple[Problem, np.ndarray, float, ObserverDiscretisation]:
    """:func:`describe_controller`'s arguments checked: the problem, gain vector, Ts, observer."""
    # the engine's scoring and simulation modules load numba: imported when first used
    from drivetune.engine.problem import Problem
    from drivetune.engine.simulation import gains_vector

    problem = problem if problem is not None else Problem(structure=structure)
    try:
        x = gains_vector(structure, gains)
    except FieldError as exc:
        raise ExportError(exc.field, exc.detail) from None
    if problem.structure != structure:
        raise ExportError(
            "structure",
            f"the gains are for Structure {structure}, the problem is for "
            f"Structure {problem.structure}",
        )
    if problem.ideal_feedback:
        raise ExportError(
            "ideal_feedback",
            "the problem feeds the true ṁs, m̈s, which a drive cannot measure; "
            "export needs the observer",
        )
    try:  # the engine's rule for a sample time (FIELD_RANGES), not a second copy of it
        Ts = problem.scenario.Ts if Ts is None else check_range("scenario.Ts", Ts)
    except FieldError as exc:
        raise ExportError("ts", f"{exc.detail} (the engine's scenario.Ts range)") from None
    discretisation = observer or problem.observer.discretisation
    if discretisation not in ("zoh", "euler"):
        raise ExportError("observer", f"must be 'zoh' or 'euler', got {discretisation!r}")
    return problem, x, Ts, discretisation


def _feedback(
    structure: int, problem: Problem, a: float, steps: int
) -> tuple[Feedback, float | None, int | None]:
    """The feedback of ``k7``, its lag coefficient ``a`` and its transport delay in samples."""
    feedback: Feedback = "none" if structure == 1 else "direct" if structure == 2 else "lag"
    lag: float | None = a if feedback == "lag" else None
    delay: int | None = None
    if structure == 3 and problem.delay == "transport":
        feedback, lag, delay = "transport", None, steps
        if delay > MAX_DELAY_STEPS:
            raise ExportError(
                "td", f"a transport delay of {delay} samples exceeds {MAX_DELAY_STEPS:,} samples"
            )
    return feedback, lag, delay


def describe_controller(
    structure: int,
    gains: Mapping[str, float],
    *,
    problem: Problem | None = None,
    Ts: float | None = None,
    observer: ObserverDiscretisation | None = None,
    source: Mapping[str, Any] | None = None,
    stable: bool | None = None,
) -> ControllerDescription:
    """Describe the discrete controller of ``gains`` as tuned on ``problem``.

    Parameters
    ----------
    structure : int
        Control structure 1, 2 or 3 (eqs. 2-3).
    gains : mapping
        The structure's gains by name (:data:`drivetune.engine.GAIN_NAMES`).
    problem : Problem, optional
        The problem the gains were tuned on (plant, observer, delay kind, sample time); default
        the structure's default problem (MODEL.md).
    Ts : float, optional
        The drive's sample time in seconds; default the problem's. Every coefficient is derived
        at this rate.
    observer : "zoh" or "euler", optional
        The observer's discretisation; default the problem's (exact ZOH unless it says Euler).
    source : mapping, optional
        Provenance to record (study id, run id and index, …), printed in every rendering.
    stable : bool, optional
        Whether the gains are stable on ``problem`` (a stored run's flag); evaluated on
        ``problem`` (eq. 23's flags) when omitted. False adds :data:`UNSTABLE_WARNING`.

    Raises
    ------
    ExportError
        For gains outside the engine's limits, a structure that does not match the problem, an
        ideal-feedback problem (a drive cannot measure ṁs), a bad ``Ts`` or an oversized delay.
    """
    # the engine's simulation module loads numba: imported when first used
    from drivetune.engine.simulation import controller_coefficients

    problem, x, Ts, discretisation = _checked_inputs(structure, gains, problem, Ts, observer)
    observer_params = replace(problem.observer, discretisation=discretisation)
    ctrl, steps = controller_coefficients(structure, x[None, :], Ts, problem.delay)
    kp, ki, k1, k4, k7, a = (float(v) for v in ctrl[:, 0])
    feedback, lag, delay = _feedback(structure, problem, a, int(steps[0]))
    observer_T1 = observer_params.motor_time_constant(problem.plant.T1)
    phi, gamma = discrete_observer(observer_T1, observer_params, Ts)
    names = GAIN_NAMES[structure]
    return ControllerDescription(
        structure=structure,
        gains=tuple((name, float(v)) for name, v in zip(names, x, strict=True)),
        Ts=Ts,
        kp=kp,
        ki=ki,
        k1=k1,
        k4=k4,
        k7=k7,
        feedback=feedback,
        lag_coefficient=lag,
        delay_steps=delay,
        torque_limit=problem.plant.torque_limit,
        observer=ObserverCoefficients(
            xi=observer_params.xi,
            omega=observer_params.omega,
            discretisation=discretisation,
            T1=observer_T1,
            q=observer_params.gains(observer_T1),
            phi=_rows(phi),
            gamma=_rows(gamma),
        ),
        state=state_vector(feedback, delay),
        operations=operations(feedback, delay),
        problem_json=json.dumps(problem.to_dict(), sort_keys=True, separators=(",", ":")),
        problem_hash=problem.problem_hash(),
        tuned_Ts=problem.scenario.Ts,
        source=tuple((str(k), str(v)) for k, v in (source or {}).items()),
        stable=bool(problem.evaluate(x[None, :]).stable[0]) if stable is None else stable,
        stable_at_Ts=_stable_at(problem, dict(zip(names, x, strict=True)), Ts, observer_params),
    )


def _stable_at(
    problem: Problem, gains: Mapping[str, float], Ts: float, observer: Observer
) -> bool | None:
    """Whether the linearised loop of the gains (no torque limit) is stable at every inertia of
    ``problem`` when sampled every ``Ts``: its spectral radius below 1 (True without analysis at
    the problem's own Ts, where eq. 23's flags have spoken; None when the loop has too many
    states to analyse, a long transport delay at a fast rate).

    Not eq. (23)'s linear-stability flag: it squares the loop matrix a fixed number of times,
    a horizon in samples, so at a much faster rate a slow but decaying mode would read as
    growing."""
    from drivetune.engine.stability import stability_sweep  # numba: imported when first used

    if Ts == problem.scenario.Ts:
        return True
    try:
        sweep = stability_sweep(
            problem.structure, gains, t2_scales=problem.inertia, plant=problem.plant,
            observer=observer, Ts=Ts, delay=problem.delay, ideal_feedback=problem.ideal_feedback,
        )  # fmt: skip
    except FieldError:  # more delay samples than the analysis takes
        return None
    return sweep.stable


def _rows(matrix: np.ndarray) -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(float(v) for v in row) for row in matrix)


def state_vector(feedback: Feedback, delay_steps: int | None) -> tuple[StateVariable, ...]:
    """The controller's state, in the order the C struct and the JSON list it (all zero at start,
    as in the engine's loop: the drive at rest, no torque, an empty delay line). ASCII only."""
    state = [
        StateVariable("observer", "[w1_hat, ms_hat, dms_hat, ddms_hat]",
                      "[p.u., p.u., p.u./s, p.u./s^2]", 4, 0.0,
                      "disturbance observer state (eqs. 17-22)"),
        StateVariable("torque", "me", "p.u.", 1, 0.0,
                      "electromagnetic torque reference: the velocity-form integrator, clamped"),
        StateVariable("y_prev", "y(k-1)", "p.u.", 1, 0.0,
                      "the previous sample's feedback signal y = w1m + k7*z"),
    ]  # fmt: skip
    if feedback == "lag":
        state.append(
            StateVariable("lag", "z", "p.u./s", 1, 0.0, "Structure 3's first-order lag of dms")
        )
    if feedback == "transport":
        assert delay_steps is not None
        state.append(
            StateVariable("delay_line", "dms(k-d..k)", "p.u./s", delay_steps + 1, 0.0,
                          "ring buffer of the last d + 1 observer estimates of dms")
        )  # fmt: skip
        state.append(
            StateVariable("delay_head", "slot", "index", 1, 0.0,
                          "the ring buffer's slot written at this sample")
        )  # fmt: skip
    return tuple(state)


def operations(feedback: Feedback, delay_steps: int | None) -> tuple[str, ...]:
    """The per-sample order of operations (MODEL.md section 4) as ASCII equations."""
    steps = [
        "read w1m, the measured motor speed (p.u.), and wr, the speed reference (p.u.), at t_k",
        "dms = observer[2], ddms = observer[3]: the observer's dms_hat, ddms_hat (predicted at "
        "t_(k-1))",
    ]
    if feedback == "none":
        steps.append("y = w1m  (Structure 1: k7 = 0)")
    elif feedback == "direct":
        steps.append("y = w1m + k7*dms  (Structure 2: F = 1)")
    elif feedback == "lag":
        steps.append("lag = a*lag + (1 - a)*dms; y = w1m + k7*lag  (Structure 3, 1/(td*s + 1))")
    else:
        assert delay_steps is not None
        steps.append(
            "delay_line[delay_head] = dms; delay_head = (delay_head + 1) mod "
            f"{delay_steps + 1}; y = w1m + k7*delay_line[delay_head]  (Structure 3, transport "
            f"delay of d = {delay_steps} samples; zeros until the line fills)"
        )
    feedbacks = "k1*dms - k4*ddms" if feedback == "none" else "k1*dms"
    steps += [
        f"torque = clamp(torque + Ts*(ki*(wr - y) - {feedbacks}) - kp*(y - y_prev), "
        "-torque_limit, +torque_limit); y_prev = y  (velocity form, eqs. 2-3)",
        "apply torque as the torque reference and hold it until t_(k+1) (zero-order hold)",
        "observer = phi*observer + gamma*[torque, w1m]  (eqs. 17-22, with the applied torque)",
    ]
    return tuple(steps)
