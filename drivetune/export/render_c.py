"""The controller as C99: one header and one source, no allocation, no libm, float or double.

The step performs the engine's arithmetic in the engine's order (:mod:`.description`), term by
term, so a ``double`` build compiled without FMA contraction (``-ffp-contract=off``; the default
of ``gcc -std=c99``) follows the engine to rounding. Coefficients are ``static const`` in the
source; the state is a plain struct the caller owns (Structure 3's transport delay is a
fixed-size ring buffer inside it).
"""

from __future__ import annotations

from drivetune.export.comments import OBSERVER_OPERANDS, titled_lines
from drivetune.export.description import PI_DISCRETISATION, ControllerDescription
from drivetune.export.numbers import Real, c_literal, check_real

HEADER = "drivetune_ctrl.h"
SOURCE = "drivetune_ctrl.c"
GUARD = "DRIVETUNE_CTRL_H"


def _block(lines: list[str]) -> str:
    body = "\n".join(f" * {line}".rstrip() for line in lines)
    return f"/*\n{body}\n */\n"


def render_header(d: ControllerDescription, real: Real) -> str:
    """``drivetune_ctrl.h``: the real type, the state struct and the two functions."""
    fields = [
        "    drivetune_real observer[4]; /* w1_hat, ms_hat, dms_hat, ddms_hat (p.u., p.u., "
        "p.u./s, p.u./s^2) */",
        "    drivetune_real torque;      /* me, p.u.: the velocity-form integrator, clamped */",
        "    drivetune_real y_prev;      /* y of the previous sample, p.u. */",
    ]
    macros = [
        f"#define DRIVETUNE_CTRL_STRUCTURE {d.structure}",
        f"#define DRIVETUNE_CTRL_TS {c_literal(d.Ts, 'double')} /* sample time, s */",
        f"#define DRIVETUNE_CTRL_TORQUE_LIMIT {c_literal(d.torque_limit, 'double')} /* p.u. */",
    ]
    if d.integral_time is not None:
        macros.append(
            f"#define DRIVETUNE_CTRL_TN {c_literal(d.integral_time, 'double')} /* integral time "
            "Tn = kp/ki, s */"
        )
    macros.append(
        f'#define DRIVETUNE_CTRL_PI_DISCRETISATION "{PI_DISCRETISATION}" /* velocity form */'
    )
    macros.append(f'#define DRIVETUNE_CTRL_OBSERVER_DISCRETISATION "{d.observer.discretisation}"')
    if d.feedback == "lag":
        fields.append("    drivetune_real lag;         /* z: Structure 3's lag of dms, p.u./s */")
    if d.feedback == "transport":
        macros.append(
            f"#define DRIVETUNE_CTRL_DELAY_LEN {d.delay_length}u /* d + 1 slots, d = "
            f"{d.delay_steps} samples */"
        )
        fields.append(
            "    drivetune_real delay_line[DRIVETUNE_CTRL_DELAY_LEN]; /* the last d + 1 dms */"
        )
        fields.append("    unsigned long delay_head;   /* slot written at this sample */")
    return (
        _block(titled_lines(HEADER, d, real))
        + f"#ifndef {GUARD}\n#define {GUARD}\n\n"
        + f"typedef {real} drivetune_real;\n\n"
        + "\n".join(macros)
        + "\n\n/* The controller's state: drivetune_ctrl_init sets it before the first step. */\n"
        + "typedef struct drivetune_ctrl_state {\n"
        + "\n".join(fields)
        + "\n} drivetune_ctrl_state;\n\n"
        + "/* Zero state: the drive at rest, no torque (as in the engine's runs). */\n"
        + "void drivetune_ctrl_init(drivetune_ctrl_state *state);\n\n"
        + "/* One sample: measured motor speed and speed reference in p.u.; returns the torque\n"
        + " * reference in p.u. (clamped to +-DRIVETUNE_CTRL_TORQUE_LIMIT), to hold until the\n"
        + " * next call, DRIVETUNE_CTRL_TS seconds later. */\n"
        + "drivetune_real drivetune_ctrl_step(drivetune_ctrl_state *state, "
        + "drivetune_real w1_measured,\n"
        + "                                  drivetune_real w_ref);\n\n"
        + f"#endif /* {GUARD} */\n"
    )


def _const(name: str, value: float, real: Real, unit: str) -> str:
    return f"static const drivetune_real {name} = {c_literal(value, real)}; /* {unit} */"


def _matrix(name: str, rows: tuple[tuple[float, ...], ...], real: Real) -> str:
    body = ",\n".join("    {" + ", ".join(c_literal(v, real) for v in row) + "}" for row in rows)
    return f"static const drivetune_real {name}[{len(rows)}][{len(rows[0])}] = {{\n{body}\n}};"


def render_source(d: ControllerDescription, real: Real) -> str:
    """``drivetune_ctrl.c``: the coefficients and the step, in the engine's order."""
    # one function: a renderer: its lines are the C file's lines, in order
    consts = [
        _const("TS", d.Ts, real, "s"),
        _const("KP", d.kp, real, "p.u./p.u."),
        _const("KI", d.ki, real, "1/s"),
        _const("K1", d.k1, real, "p.u./p.u."),
    ]
    if d.structure == 1:
        consts.append(_const("K4", d.k4, real, "s"))
    else:
        consts.append(_const("K7", d.k7, real, "s"))
    if d.feedback == "lag":
        assert d.lag_coefficient is not None
        consts.append(_const("LAG_A", d.lag_coefficient, real, "a = exp(-Ts/td)"))
        consts.append(_const("LAG_B", 1.0 - d.lag_coefficient, real, "1 - a"))
    consts.append(_const("TORQUE_LIMIT", d.torque_limit, real, "p.u."))
    consts.append(
        "/* observer: x(k+1) = PHI*x(k) + GAMMA*[me(k), w1m(k)], x = [w1_hat, ms_hat, dms_hat, "
        "ddms_hat]\n * ("
        + ("exact zero-order hold" if d.observer.discretisation == "zoh" else "forward Euler")
        + f" of eqs. 17-22 at Ts; q = {', '.join(repr(q) for q in d.observer.q)}) */"
    )
    consts.append(_matrix("PHI", d.observer.phi, real))
    consts.append(_matrix("GAMMA", d.observer.gamma, real))

    init = [
        "    unsigned int i;",
        "    for (i = 0u; i < 4u; ++i) {",
        "        state->observer[i] = 0;",
        "    }",
        "    state->torque = 0;",
        "    state->y_prev = 0;",
    ]
    if d.feedback == "lag":
        init.append("    state->lag = 0;")
    if d.feedback == "transport":
        init += [
            "    {",
            "        unsigned long j;",
            "        for (j = 0u; j < DRIVETUNE_CTRL_DELAY_LEN; ++j) {",
            "            state->delay_line[j] = 0;",
            "        }",
            "    }",
            "    state->delay_head = 0u;",
        ]

    step = [
        "    const drivetune_real x0 = state->observer[0];",
        "    const drivetune_real x1 = state->observer[1];",
        "    const drivetune_real dms = state->observer[2];",
        "    const drivetune_real ddms = state->observer[3];",
        "    drivetune_real y;",
        "    drivetune_real increment;",
        "    drivetune_real torque;",
        "",
    ]
    if d.feedback == "none":
        step.append("    y = w1_measured;")
    elif d.feedback == "direct":
        step.append("    y = w1_measured + K7 * dms;")
    elif d.feedback == "lag":
        step.append("    state->lag = LAG_A * state->lag + LAG_B * dms;")
        step.append("    y = w1_measured + K7 * state->lag;")
    else:
        step += [
            "    state->delay_line[state->delay_head] = dms;",
            "    state->delay_head = (state->delay_head + 1u == DRIVETUNE_CTRL_DELAY_LEN)",
            "                            ? 0u : state->delay_head + 1u;",
            "    y = w1_measured + K7 * state->delay_line[state->delay_head];",
        ]
    derivative = " - K4 * ddms" if d.structure == 1 else ""
    step += [
        f"    increment = TS * (KI * (w_ref - y) - K1 * dms{derivative})"
        " - KP * (y - state->y_prev);",
        "    state->y_prev = y;",
        "    torque = state->torque + increment;",
        "    if (torque < -TORQUE_LIMIT) {",
        "        torque = -TORQUE_LIMIT;",
        "    }",
        "    if (torque > TORQUE_LIMIT) {",
        "        torque = TORQUE_LIMIT;",
        "    }",
        "    state->torque = torque;",
        "",
        "    /* observer, with the torque applied over this sample and the measured speed */",
    ]
    for r in range(4):
        terms = " + ".join(f"PHI[{r}][{c}] * {v}" for c, v in enumerate(OBSERVER_OPERANDS))
        step.append(f"    state->observer[{r}] = {terms}")
        step.append(f"        + GAMMA[{r}][0] * torque + GAMMA[{r}][1] * w1_measured;")
    step.append("    return torque;")

    return (
        _block(titled_lines(SOURCE, d, real))
        + f'#include "{HEADER}"\n\n'
        + "\n".join(consts)
        + "\n\nvoid drivetune_ctrl_init(drivetune_ctrl_state *state)\n{\n"
        + "\n".join(init)
        + "\n}\n\n"
        + "drivetune_real drivetune_ctrl_step(drivetune_ctrl_state *state, "
        + "drivetune_real w1_measured,\n"
        + "                                  drivetune_real w_ref)\n{\n"
        + "\n".join(step)
        + "\n}\n"
    )


def render_c(d: ControllerDescription, real: str = "double") -> dict[str, str]:
    """Both C files by name."""
    checked = check_real(real)
    return {HEADER: render_header(d, checked), SOURCE: render_source(d, checked)}
