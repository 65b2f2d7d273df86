"""The controller as a dependency-free Python module: the reference implementation of the step.

The generated module has ``init() -> State`` and ``step(state, w1_measured, w_ref) -> torque``
doing the C export's arithmetic in the same order (Python floats are IEEE doubles and never
contract a multiply-add), so it is also the double C build's oracle.
"""

from __future__ import annotations

from drivetune.export.comments import OBSERVER_OPERANDS, titled_lines
from drivetune.export.description import PI_DISCRETISATION, ControllerDescription

MODULE = "drivetune_ctrl.py"


def _matrix(rows: tuple[tuple[float, ...], ...]) -> str:
    return "(\n" + "".join(f"    ({', '.join(repr(v) for v in row)}),\n" for row in rows) + ")"


def render_python(d: ControllerDescription) -> dict[str, str]:
    """``drivetune_ctrl.py`` by name."""
    # one function: a renderer: its lines are the module's lines, in order
    doc = "\n".join(line.rstrip() for line in titled_lines(MODULE, d, "double (Python float)"))
    consts = [
        f"TS = {d.Ts!r}  # s",
        f"KP = {d.kp!r}  # p.u./p.u.",
        f"KI = {d.ki!r}  # 1/s",
        f"K1 = {d.k1!r}  # p.u./p.u.",
    ]
    consts.append(f"K4 = {d.k4!r}  # s" if d.structure == 1 else f"K7 = {d.k7!r}  # s")
    consts.append(f"TN = {d.integral_time!r}  # s, integral time kp/ki (None: ki = 0)")
    consts.append(f"PI_DISCRETISATION = {PI_DISCRETISATION!r}")
    consts.append(f"OBSERVER_DISCRETISATION = {d.observer.discretisation!r}")
    slots = ["observer", "torque", "y_prev"]
    init = [
        "        self.observer = [0.0, 0.0, 0.0, 0.0]  # w1_hat, ms_hat, dms_hat, ddms_hat",
        "        self.torque = 0.0  # me, p.u.",
        "        self.y_prev = 0.0  # p.u.",
    ]
    if d.feedback == "lag":
        assert d.lag_coefficient is not None
        consts.append(f"LAG_A = {d.lag_coefficient!r}  # a = exp(-Ts/td)")
        consts.append(f"LAG_B = {1.0 - d.lag_coefficient!r}  # 1 - a")
        slots.append("lag")
        init.append("        self.lag = 0.0  # z, p.u./s")
    if d.feedback == "transport":
        consts.append(f"DELAY_LEN = {d.delay_length}  # d + 1 slots, d = {d.delay_steps} samples")
        slots += ["delay_line", "delay_head"]
        init.append("        self.delay_line = [0.0] * DELAY_LEN")
        init.append("        self.delay_head = 0")
    consts.append(f"TORQUE_LIMIT = {d.torque_limit!r}  # p.u.")
    consts.append(
        "# observer: x(k+1) = PHI*x(k) + GAMMA*[me(k), w1m(k)], x = [w1_hat, ms_hat, dms_hat, "
        "ddms_hat]"
    )
    consts.append(f"PHI = {_matrix(d.observer.phi)}")
    consts.append(f"GAMMA = {_matrix(d.observer.gamma)}")

    if d.feedback == "none":
        feedback = ["    y = w1_measured"]
    elif d.feedback == "direct":
        feedback = ["    y = w1_measured + K7 * dms"]
    elif d.feedback == "lag":
        feedback = [
            "    state.lag = LAG_A * state.lag + LAG_B * dms",
            "    y = w1_measured + K7 * state.lag",
        ]
    else:
        feedback = [
            "    state.delay_line[state.delay_head] = dms",
            "    head = state.delay_head + 1",
            "    state.delay_head = 0 if head == DELAY_LEN else head",
            "    y = w1_measured + K7 * state.delay_line[state.delay_head]",
        ]
    derivative = " - K4 * ddms" if d.structure == 1 else ""
    observer = []
    for r in range(4):
        terms = " + ".join(f"PHI[{r}][{c}] * {v}" for c, v in enumerate(OBSERVER_OPERANDS))
        observer.append(f"        {terms}")
        observer.append(f"        + GAMMA[{r}][0] * torque + GAMMA[{r}][1] * w1_measured,")
    lines = [
        f'"""{doc}\n"""',
        "",
        *consts,
        "",
        "",
        "class State:",
        '    """The controller state; a new one is the zero state (the drive at rest)."""',
        "",
        f"    __slots__ = {tuple(slots)!r}",
        "",
        "    def __init__(self) -> None:",
        *init,
        "",
        "",
        "def init() -> State:",
        '    """A fresh zero state."""',
        "    return State()",
        "",
        "",
        "def step(state: State, w1_measured: float, w_ref: float) -> float:",
        '    """One sample: measured motor speed, reference (p.u.) -> torque reference (p.u.)."""',
        "    x0, x1, dms, ddms = state.observer",
        *feedback,
        f"    increment = TS * (KI * (w_ref - y) - K1 * dms{derivative}) - KP * (y - state.y_prev)",
        "    state.y_prev = y",
        "    torque = state.torque + increment",
        "    if torque < -TORQUE_LIMIT:",
        "        torque = -TORQUE_LIMIT",
        "    if torque > TORQUE_LIMIT:",
        "        torque = TORQUE_LIMIT",
        "    state.torque = torque",
        "    state.observer = [",
        *observer,
        "    ]",
        "    return torque",
        "",
    ]
    return {MODULE: "\n".join(lines)}
