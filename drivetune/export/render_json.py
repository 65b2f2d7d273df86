"""The controller as JSON: every coefficient named and with its unit, the state, the order.

Numbers are written with Python's shortest round-trip repr, so parsing the file gives back the
exact doubles the engine uses.
"""

from __future__ import annotations

import json
from typing import Any

from drivetune.export.description import (
    PI_DISCRETISATION,
    PI_DISCRETISATION_TEXT,
    ControllerDescription,
)

DOCUMENT = "drivetune_ctrl.json"
FORMAT_VERSION = 1


def _q(value: float | int | None, unit: str, meaning: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {"value": value, "unit": unit}
    if meaning:
        out["meaning"] = meaning
    return out


GAIN_UNITS = {
    "kp": ("p.u./p.u.", "proportional gain on y"),
    "ki": ("1/s", "integral gain on wr - y"),
    "k1": ("p.u./p.u.", "feedback gain on the torsional torque (velocity form: on dms)"),
    "k4": ("s", "feedback gain on the torsional torque's derivative (velocity form: on ddms)"),
    "k7": ("s", "gain of F(dms) in the fed-back speed y = w1 + k7*F(dms)"),
    "td": ("s", "time constant of Structure 3's F(s)"),
}


def controller_document(d: ControllerDescription) -> dict[str, Any]:
    """The JSON document as a dict."""
    # one function: a renderer: its keys are the JSON document's keys, in order
    controller: dict[str, Any] = {
        "law": "velocity-form PI with torsional-torque derivative feedback (eqs. 2-3)",
        "coefficients": {
            name: _q(getattr(d, name), *GAIN_UNITS[name]) for name in ("kp", "ki", "k1", "k4", "k7")
        },
        "feedback": d.feedback,
        "torque_limit": _q(d.torque_limit, "p.u.", "|torque| is clamped to this"),
    }
    if d.lag_coefficient is not None:
        controller["lag_coefficient"] = _q(d.lag_coefficient, "1", "a = exp(-Ts/td)")
    if d.delay_steps is not None:
        controller["delay_steps"] = _q(d.delay_steps, "samples", "d = round(td/Ts)")
    o = d.observer
    return {
        "format": "drivetune-controller",
        "format_version": FORMAT_VERSION,
        "generated_by": f"drivetune {d.version}",
        "citation": d.citation,
        "structure": d.structure,
        "stable": d.stable and d.stable_at_Ts is not False,
        **({} if d.warning is None else {"warning": d.warning}),
        "gains": {name: _q(value, *GAIN_UNITS[name]) for name, value in d.gains},
        "sample_time": _q(d.Ts, "s", "the rate every coefficient is derived for"),
        "tuned_sample_time": _q(d.tuned_Ts, "s", "the problem's sample time"),
        "integral_time": _q(
            d.integral_time,
            "s",
            "Tn = kp/ki (null when ki = 0: no integral action)",
        ),
        "discretisation": {
            "pi": PI_DISCRETISATION,
            "pi_meaning": PI_DISCRETISATION_TEXT,
            "observer": o.discretisation,
        },
        "controller": controller,
        "observer": {
            "kind": "fourth-order integral disturbance observer (eqs. 17-22)",
            "discretisation": o.discretisation,
            "xi": _q(o.xi, "1"),
            "omega": _q(o.omega, "1/s"),
            "T1": _q(o.T1, "s", "motor time constant (the observer uses only T1)"),
            "q": {
                "q1": _q(o.q[0], "1"),
                "q2": _q(o.q[1], "1/s"),
                "q3": _q(o.q[2], "1/s^2"),
                "q4": _q(o.q[3], "1/s^3"),
            },
            "state": ["w1_hat", "ms_hat", "dms_hat", "ddms_hat"],
            "state_units": ["p.u.", "p.u.", "p.u./s", "p.u./s^2"],
            "inputs": ["torque (applied, after the clamp)", "w1_measured"],
            "input_units": ["p.u.", "p.u."],
            "update": "x(k+1) = phi x(k) + gamma [torque(k), w1_measured(k)]",
            "phi": [list(row) for row in o.phi],
            "gamma": [list(row) for row in o.gamma],
        },
        "inputs": [
            {"name": "w1_measured", "unit": "p.u.", "meaning": "measured motor speed at t_k"},
            {"name": "w_ref", "unit": "p.u.", "meaning": "speed reference at t_k"},
        ],
        "output": {
            "name": "torque",
            "unit": "p.u.",
            "meaning": "electromagnetic torque reference, held until t_(k+1)",
        },
        "state": [
            {
                "name": s.name,
                "symbol": s.symbol,
                "unit": s.unit,
                "size": s.size,
                "initial": s.initial,
                "meaning": s.meaning,
            }
            for s in d.state
        ],
        "order_of_operations": list(d.operations),
        "problem": json.loads(d.problem_json),
        "problem_hash": d.problem_hash,
        "source": dict(d.source),
    }


def render_json(d: ControllerDescription) -> dict[str, str]:
    """``drivetune_ctrl.json`` by name."""
    return {DOCUMENT: json.dumps(controller_document(d), indent=2, allow_nan=False) + "\n"}
