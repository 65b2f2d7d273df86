"""The controller as an FMI 2.0 co-simulation FMU with source code, built on the C99 export.

The archive holds ``modelDescription.xml`` and ``sources/``: the double C export
(:mod:`.render_c`, unchanged) and ``drivetune_ctrl_fmi2.c``, the FMI 2.0 co-simulation interface
around it. The importing tool compiles the sources against its own FMI 2.0 headers
(``fmi2Functions.h`` and the two it includes, as the standard specifies for source-code FMUs);
no binary is shipped.

Interface (value references in brackets):

- inputs ``w1_measured`` [0] and ``w_ref`` [1] (p.u.), output ``torque`` [2] (p.u.), with direct
  feedthrough: the torque read at a communication point is the controller's sample there, computed
  from the inputs set at that point; ``fmi2DoStep(t, Ts)`` commits that sample and holds the torque
  until ``t + Ts`` (MODEL.md section 4). The communication step must be ``Ts``
  (``canHandleVariableCommunicationStepSize="false"``; the ``DefaultExperiment`` says so).
- the tuned gains, ``Ts``, the integral time ``Tn = kp/ki``, the torque limit, the observer's
  ``xi``, ``omega``, ``T1`` and ``q1..q4`` (and Structure 3's lag coefficient or delay length) as
  ``calculatedParameter`` variables carrying their values as start values, plus the PI's and the
  observer's discretisation as strings. They document the export; changing one means exporting
  again (the observer's matrices are derived from them), so setting one is an error.
"""

from __future__ import annotations

import hashlib
import uuid
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

from drivetune.export.comments import titled_lines
from drivetune.export.description import (
    PI_DISCRETISATION,
    PI_DISCRETISATION_TEXT,
    ControllerDescription,
)
from drivetune.export.render_c import HEADER, SOURCE, render_c
from drivetune.export.render_json import GAIN_UNITS

MODEL_IDENTIFIER = "drivetune_ctrl"
MODEL_DESCRIPTION = "modelDescription.xml"
INTERFACE = "drivetune_ctrl_fmi2.c"
FMU_SUFFIX = ".fmu"
#: The inputs' and the output's value references.
VR_W1_MEASURED, VR_W_REF, VR_TORQUE = 0, 1, 2
#: Relative tolerance on the communication step: ``|h - Ts| <= STEP_TOLERANCE * Ts``.
STEP_TOLERANCE = 1e-9

#: Units used by the variables, as FMI 2.0 ``Unit`` elements (exponents of the SI base units).
_UNITS = {
    "p.u.": "",
    "1": "",
    "s": ' s="1"',
    "1/s": ' s="-1"',
    "1/s2": ' s="-2"',
    "1/s3": ' s="-3"',
}
_UNIT_OF = {"p.u./p.u.": "1", "1/s^2": "1/s2", "1/s^3": "1/s3"}


@dataclass(frozen=True)
class Parameter:
    """One documented ``calculatedParameter`` of the FMU."""

    name: str
    kind: str  # "Real", "Integer" or "String"
    value: float | int | str
    unit: str
    description: str


def parameters(d: ControllerDescription) -> tuple[Parameter, ...]:
    """The FMU's parameters, in value-reference order from 3."""
    out = [Parameter("Ts", "Real", d.Ts, "s", "sample time: the communication step size")]
    if d.integral_time is not None:
        out.append(Parameter("Tn", "Real", d.integral_time, "s", "integral time Tn = kp/ki"))
    for name, value in d.gains:
        unit, meaning = GAIN_UNITS[name]
        out.append(Parameter(name, "Real", value, _UNIT_OF.get(unit, unit), meaning))
    out.append(
        Parameter("torque_limit", "Real", d.torque_limit, "p.u.", "|torque| is clamped to this")
    )
    o = d.observer
    out += [
        Parameter("observer_xi", "Real", o.xi, "1", "observer damping xi_o (eqs. 17-22)"),
        Parameter("observer_omega", "Real", o.omega, "1/s", "observer bandwidth omega_o"),
        Parameter("observer_T1", "Real", o.T1, "s", "motor time constant the observer uses"),
    ]
    for i, (q, unit) in enumerate(zip(o.q, ("1", "1/s", "1/s2", "1/s3"), strict=True), start=1):
        out.append(Parameter(f"observer_q{i}", "Real", q, unit, f"observer gain q{i}"))
    if d.lag_coefficient is not None:
        out.append(
            Parameter("lag_a", "Real", d.lag_coefficient, "1", "Structure 3's lag a = exp(-Ts/td)")
        )
    if d.delay_steps is not None:
        out.append(
            Parameter("delay_steps", "Integer", d.delay_steps, "", "transport delay d = td/Ts")
        )
    out += [
        Parameter("pi_discretisation", "String", PI_DISCRETISATION, "", PI_DISCRETISATION_TEXT),
        Parameter(
            "observer_discretisation",
            "String",
            o.discretisation,
            "",
            "zoh: exact zero-order hold; euler: forward Euler",
        ),
    ]
    return tuple(out)


def fmu_guid(sources: dict[str, str]) -> str:
    """A GUID derived from the C export's text: the same controller gives the same GUID."""
    digest = hashlib.sha256("\0".join(sources[k] for k in sorted(sources)).encode()).digest()
    return "{" + str(uuid.UUID(bytes=digest[:16], version=5)) + "}"


def _number(value: float | int | str) -> str:
    return repr(value) if isinstance(value, float) else str(value)


def render_model_description(d: ControllerDescription, guid: str) -> str:
    """``modelDescription.xml`` (FMI 2.0, co-simulation, source code)."""
    # one function: a renderer: its lines are the XML document's lines, in order
    params = parameters(d)
    structure = {1: "Structure 1", 2: "Structure 2", 3: "Structure 3"}[d.structure]
    gains = ", ".join(f"{name} = {value!r}" for name, value in d.gains)
    description = (
        f"drivetune speed controller of a two-mass drive ({structure}; {gains}; Ts = {d.Ts!r} s), "
        "with the fourth-order integral disturbance observer (Kahsay et al., Energies 2026)"
        + ("" if d.warning is None else f". WARNING: {d.warning}")
    )
    units = sorted({p.unit for p in params if p.kind == "Real"} | {"p.u."})
    variables = [
        _variable("w1_measured", VR_W1_MEASURED, "input", "discrete", None, "Real", 0.0, "p.u.",
                  "measured motor speed at the communication point"),
        _variable("w_ref", VR_W_REF, "input", "discrete", None, "Real", 0.0, "p.u.",
                  "speed reference at the communication point"),
        _variable("torque", VR_TORQUE, "output", "discrete", "calculated", "Real", None, "p.u.",
                  "electromagnetic torque reference: the sample at this point, held for Ts"),
    ]  # fmt: skip
    for vr, p in enumerate(params, start=3):
        variables.append(
            _variable(
                p.name,
                vr,
                "calculatedParameter",
                "fixed",
                "approx",
                p.kind,
                p.value,
                p.unit,
                p.description,
            )  # fmt: skip
        )
    torque_index = VR_TORQUE + 1  # ModelVariables are numbered from 1
    initial = [f'      <Unknown index="{torque_index}" dependencies="1 2"/>']
    initial += [
        f'      <Unknown index="{vr + 1}" dependencies=""/>' for vr in range(3, 3 + len(params))
    ]
    unit_lines = [
        f"    <Unit name={quoteattr(u)}><BaseUnit{_UNITS[u]}/></Unit>"
        if _UNITS[u]
        else f"    <Unit name={quoteattr(u)}/>"
        for u in units
    ]
    return "\n".join(
        [
            '<?xml version="1.0" encoding="UTF-8"?>',
            f'<fmiModelDescription fmiVersion="2.0" modelName="{MODEL_IDENTIFIER}" '
            f"guid={quoteattr(guid)} description={quoteattr(description)} "
            f'generationTool="drivetune {d.version}" version={quoteattr(d.problem_hash[:12])} '
            'variableNamingConvention="flat" numberOfEventIndicators="0">',
            f'  <CoSimulation modelIdentifier="{MODEL_IDENTIFIER}" needsExecutionTool="false" '
            'canHandleVariableCommunicationStepSize="false" canInterpolateInputs="false" '
            'maxOutputDerivativeOrder="0" canRunAsynchronuously="false" '
            'canBeInstantiatedOnlyOncePerProcess="false" '
            'canNotUseMemoryManagementFunctions="false" '
            'canGetAndSetFMUstate="false" canSerializeFMUstate="false" '
            'providesDirectionalDerivative="false">',
            "    <SourceFiles>",
            f'      <File name="{SOURCE}"/>',
            f'      <File name="{INTERFACE}"/>',
            "    </SourceFiles>",
            "  </CoSimulation>",
            "  <UnitDefinitions>",
            *unit_lines,
            "  </UnitDefinitions>",
            f'  <DefaultExperiment startTime="0.0" stepSize="{d.Ts!r}"/>',
            "  <ModelVariables>",
            *variables,
            "  </ModelVariables>",
            "  <ModelStructure>",
            "    <Outputs>",
            f'      <Unknown index="{torque_index}" dependencies="1 2"/>',
            "    </Outputs>",
            "    <InitialUnknowns>",
            *initial,
            "    </InitialUnknowns>",
            "  </ModelStructure>",
            "</fmiModelDescription>",
            "",
        ]
    )


def _variable(
    name: str,
    vr: int,
    causality: str,
    variability: str,
    initial: str | None,
    kind: str,
    start: float | int | str | None,
    unit: str,
    description: str,
) -> str:
    attrs = f'name={quoteattr(name)} valueReference="{vr}" description={quoteattr(description)}'
    attrs += f' causality="{causality}" variability="{variability}"'
    if initial is not None:
        attrs += f' initial="{initial}"'
    typed = f"<{kind}"
    if kind == "Real" and unit:
        typed += f" unit={quoteattr(unit)}"
    if start is not None:
        typed += f" start={quoteattr(_number(start))}"
    return f"    <ScalarVariable {attrs}>\n      {typed}/>\n    </ScalarVariable>"


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def render_interface(d: ControllerDescription, guid: str) -> str:
    """``drivetune_ctrl_fmi2.c``: the FMI 2.0 co-simulation functions around the C export."""
    params = parameters(d)
    reals = [(vr, p) for vr, p in enumerate(params, start=3) if p.kind == "Real"]
    integers = [(vr, p) for vr, p in enumerate(params, start=3) if p.kind == "Integer"]
    strings = [(vr, p) for vr, p in enumerate(params, start=3) if p.kind == "String"]
    real_cases = "\n".join(
        f"        case {vr}u: value[i] = {p.value!r}; break; /* {p.name}, {p.unit or '-'} */"
        for vr, p in reals
    )
    integer_cases = "\n".join(
        f"        case {vr}u: value[i] = {p.value}; break; /* {p.name} */" for vr, p in integers
    )
    string_cases = "\n".join(
        f"        case {vr}u: value[i] = {_c_string(str(p.value))}; break; /* {p.name} */"
        for vr, p in strings
    )
    lines = titled_lines(INTERFACE, d, "double")
    head = "/*\n" + "\n".join(f" * {line}".rstrip() for line in lines) + "\n */\n"
    return head + _INTERFACE_TEMPLATE.format(
        header=HEADER,
        guid=_c_string(guid),
        step_tolerance=repr(STEP_TOLERANCE),
        vr_w1=VR_W1_MEASURED,
        vr_wref=VR_W_REF,
        vr_torque=VR_TORQUE,
        real_cases=real_cases or "        /* none */",
        integer_cases=integer_cases or "        /* none */",
        string_cases=string_cases or "        /* none */",
    )


def render_fmu(d: ControllerDescription) -> dict[str, str]:
    """The FMU's files by archive path (``modelDescription.xml`` first, then ``sources/``)."""
    c_files = render_c(d, "double")
    guid = fmu_guid(c_files)
    return {
        MODEL_DESCRIPTION: render_model_description(d, guid),
        f"sources/{HEADER}": c_files[HEADER],
        f"sources/{SOURCE}": c_files[SOURCE],
        f"sources/{INTERFACE}": render_interface(d, guid),
    }


_INTERFACE_TEMPLATE = """\
#include <stddef.h>
#include <string.h>
#include "fmi2Functions.h"
#include "{header}"

#define DT_GUID {guid}
#define DT_STEP_TOLERANCE {step_tolerance}
#define DT_VR_W1 {vr_w1}u
#define DT_VR_WREF {vr_wref}u
#define DT_VR_TORQUE {vr_torque}u

typedef struct dt_instance {{
    fmi2CallbackFunctions functions;
    fmi2String instance_name;
    fmi2Boolean logging;
    drivetune_ctrl_state state;   /* committed at the last fmi2DoStep */
    drivetune_ctrl_state next;    /* state after the pending sample */
    fmi2Real w1_measured;
    fmi2Real w_ref;
    fmi2Real torque;
    int pending;                  /* next and torque belong to the current inputs */
    fmi2Real time;
}} dt_instance;

static void dt_log(const dt_instance *inst, fmi2Status status, fmi2String category,
                   fmi2String message)
{{
    if (inst->functions.logger != NULL && (inst->logging || status != fmi2OK)) {{
        inst->functions.logger(inst->functions.componentEnvironment, inst->instance_name,
                               status, category, message);
    }}
}}

/* The sample at the current inputs: computed once, committed by fmi2DoStep. */
static void dt_sample(dt_instance *inst)
{{
    if (!inst->pending) {{
        inst->next = inst->state;
        inst->torque = (fmi2Real)drivetune_ctrl_step(&inst->next, inst->w1_measured,
                                                     inst->w_ref);
        inst->pending = 1;
    }}
}}

static void dt_reset(dt_instance *inst)
{{
    drivetune_ctrl_init(&inst->state);
    inst->next = inst->state;
    inst->w1_measured = 0.0;
    inst->w_ref = 0.0;
    inst->torque = 0.0;
    inst->pending = 0;
    inst->time = 0.0;
}}

static fmi2Status dt_unsupported(fmi2Component c, fmi2String what)
{{
    if (c != NULL) {{
        dt_log((const dt_instance *)c, fmi2Error, "logStatusError", what);
    }}
    return fmi2Error;
}}

const char *fmi2GetTypesPlatform(void)
{{
    return fmi2TypesPlatform;
}}

const char *fmi2GetVersion(void)
{{
    return fmi2Version;
}}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{{
    (void)nCategories;
    (void)categories;
    if (c == NULL) {{
        return fmi2Error;
    }}
    ((dt_instance *)c)->logging = loggingOn;
    return fmi2OK;
}}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{{
    dt_instance probe;
    dt_instance *inst;
    char *name;
    size_t length;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL || functions->allocateMemory == NULL ||
        functions->freeMemory == NULL) {{
        return NULL;
    }}
    probe.functions = *functions;
    probe.instance_name = instanceName != NULL ? instanceName : "drivetune_ctrl";
    probe.logging = loggingOn;
    if (fmuType != fmi2CoSimulation) {{
        dt_log(&probe, fmi2Error, "logStatusError",
               "fmuType: this FMU supports co-simulation only");
        return NULL;
    }}
    if (fmuGUID == NULL || strcmp(fmuGUID, DT_GUID) != 0) {{
        dt_log(&probe, fmi2Error, "logStatusError",
               "fmuGUID: does not match this FMU's modelDescription.xml");
        return NULL;
    }}
    inst = (dt_instance *)functions->allocateMemory(1u, sizeof(dt_instance));
    length = strlen(probe.instance_name);
    name = (char *)functions->allocateMemory(length + 1u, sizeof(char));
    if (inst == NULL || name == NULL) {{
        if (inst != NULL) {{
            functions->freeMemory(inst);
        }}
        if (name != NULL) {{
            functions->freeMemory(name);
        }}
        dt_log(&probe, fmi2Error, "logStatusError", "out of memory");
        return NULL;
    }}
    memcpy(name, probe.instance_name, length + 1u);
    inst->functions = *functions;
    inst->instance_name = name;
    inst->logging = loggingOn;
    dt_reset(inst);
    return inst;
}}

void fmi2FreeInstance(fmi2Component c)
{{
    dt_instance *inst = (dt_instance *)c;
    if (inst == NULL) {{
        return;
    }}
    inst->functions.freeMemory((void *)inst->instance_name);
    inst->functions.freeMemory(inst);
}}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{{
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (c == NULL) {{
        return fmi2Error;
    }}
    ((dt_instance *)c)->time = startTime;
    return fmi2OK;
}}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{{
    return c == NULL ? fmi2Error : fmi2OK;
}}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{{
    return c == NULL ? fmi2Error : fmi2OK;
}}

fmi2Status fmi2Terminate(fmi2Component c)
{{
    return c == NULL ? fmi2Error : fmi2OK;
}}

fmi2Status fmi2Reset(fmi2Component c)
{{
    if (c == NULL) {{
        return fmi2Error;
    }}
    dt_reset((dt_instance *)c);
    return fmi2OK;
}}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{{
    dt_instance *inst = (dt_instance *)c;
    size_t i;
    if (inst == NULL || (nvr > 0u && (vr == NULL || value == NULL))) {{
        return fmi2Error;
    }}
    for (i = 0u; i < nvr; ++i) {{
        switch (vr[i]) {{
        case DT_VR_W1: value[i] = inst->w1_measured; break;
        case DT_VR_WREF: value[i] = inst->w_ref; break;
        case DT_VR_TORQUE: dt_sample(inst); value[i] = inst->torque; break;
{real_cases}
        default:
            dt_log(inst, fmi2Error, "logStatusError", "fmi2GetReal: no such Real variable");
            return fmi2Error;
        }}
    }}
    return fmi2OK;
}}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{{
    dt_instance *inst = (dt_instance *)c;
    size_t i;
    if (inst == NULL || (nvr > 0u && (vr == NULL || value == NULL))) {{
        return fmi2Error;
    }}
    for (i = 0u; i < nvr; ++i) {{
        switch (vr[i]) {{
{integer_cases}
        default:
            dt_log(inst, fmi2Error, "logStatusError", "fmi2GetInteger: no such Integer variable");
            return fmi2Error;
        }}
    }}
    return fmi2OK;
}}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{{
    (void)vr;
    (void)value;
    return nvr == 0u ? fmi2OK : dt_unsupported(c, "fmi2GetBoolean: this FMU has no Boolean");
}}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{{
    dt_instance *inst = (dt_instance *)c;
    size_t i;
    if (inst == NULL || (nvr > 0u && (vr == NULL || value == NULL))) {{
        return fmi2Error;
    }}
    for (i = 0u; i < nvr; ++i) {{
        switch (vr[i]) {{
{string_cases}
        default:
            dt_log(inst, fmi2Error, "logStatusError", "fmi2GetString: no such String variable");
            return fmi2Error;
        }}
    }}
    return fmi2OK;
}}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{{
    dt_instance *inst = (dt_instance *)c;
    size_t i;
    if (inst == NULL || (nvr > 0u && (vr == NULL || value == NULL))) {{
        return fmi2Error;
    }}
    for (i = 0u; i < nvr; ++i) {{
        if (vr[i] == DT_VR_W1) {{
            inst->w1_measured = value[i];
        }} else if (vr[i] == DT_VR_WREF) {{
            inst->w_ref = value[i];
        }} else {{
            dt_log(inst, fmi2Error, "logStatusError",
                   "fmi2SetReal: only w1_measured and w_ref can be set (the parameters document "
                   "the export: export again to change them)");
            return fmi2Error;
        }}
        inst->pending = 0;
    }}
    return fmi2OK;
}}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{{
    (void)vr;
    (void)value;
    return nvr == 0u ? fmi2OK : dt_unsupported(c, "fmi2SetInteger: no settable Integer");
}}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{{
    (void)vr;
    (void)value;
    return nvr == 0u ? fmi2OK : dt_unsupported(c, "fmi2SetBoolean: this FMU has no Boolean");
}}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{{
    (void)vr;
    (void)value;
    return nvr == 0u ? fmi2OK : dt_unsupported(c, "fmi2SetString: no settable String");
}}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{{
    (void)FMUstate;
    return dt_unsupported(c, "fmi2GetFMUstate: canGetAndSetFMUstate is false");
}}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{{
    (void)FMUstate;
    return dt_unsupported(c, "fmi2SetFMUstate: canGetAndSetFMUstate is false");
}}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{{
    (void)FMUstate;
    return dt_unsupported(c, "fmi2FreeFMUstate: canGetAndSetFMUstate is false");
}}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{{
    (void)FMUstate;
    (void)size;
    return dt_unsupported(c, "fmi2SerializedFMUstateSize: canSerializeFMUstate is false");
}}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size)
{{
    (void)FMUstate;
    (void)serializedState;
    (void)size;
    return dt_unsupported(c, "fmi2SerializeFMUstate: canSerializeFMUstate is false");
}}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate)
{{
    (void)serializedState;
    (void)size;
    (void)FMUstate;
    return dt_unsupported(c, "fmi2DeSerializeFMUstate: canSerializeFMUstate is false");
}}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{{
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return dt_unsupported(c, "fmi2GetDirectionalDerivative: not provided");
}}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{{
    (void)vr;
    (void)order;
    (void)value;
    return nvr == 0u ? fmi2OK : dt_unsupported(c, "fmi2SetRealInputDerivatives: not used");
}}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[])
{{
    (void)vr;
    (void)order;
    (void)value;
    return nvr == 0u ? fmi2OK : dt_unsupported(c, "fmi2GetRealOutputDerivatives: order 0 only");
}}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{{
    dt_instance *inst = (dt_instance *)c;
    fmi2Real error;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (inst == NULL) {{
        return fmi2Error;
    }}
    error = communicationStepSize - (fmi2Real)DRIVETUNE_CTRL_TS;
    if (error < 0.0) {{
        error = -error;
    }}
    if (error > DT_STEP_TOLERANCE * (fmi2Real)DRIVETUNE_CTRL_TS) {{
        dt_log(inst, fmi2Error, "logStatusError",
               "fmi2DoStep: communicationStepSize must be the sample time Ts (parameter Ts)");
        return fmi2Error;
    }}
    dt_sample(inst);
    inst->state = inst->next;
    inst->pending = 0;
    inst->time = currentCommunicationPoint + communicationStepSize;
    return fmi2OK;
}}

fmi2Status fmi2CancelStep(fmi2Component c)
{{
    return dt_unsupported(c, "fmi2CancelStep: fmi2DoStep never runs asynchronously");
}}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{{
    (void)s;
    (void)value;
    return dt_unsupported(c, "fmi2GetStatus: fmi2DoStep never returns fmi2Pending");
}}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{{
    if (c != NULL && s == fmi2LastSuccessfulTime && value != NULL) {{
        *value = ((const dt_instance *)c)->time;
        return fmi2OK;
    }}
    return dt_unsupported(c, "fmi2GetRealStatus: fmi2LastSuccessfulTime only");
}}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{{
    (void)s;
    (void)value;
    return dt_unsupported(c, "fmi2GetIntegerStatus: no integer status");
}}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{{
    (void)s;
    (void)value;
    return dt_unsupported(c, "fmi2GetBooleanStatus: no boolean status");
}}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{{
    (void)s;
    (void)value;
    return dt_unsupported(c, "fmi2GetStringStatus: no string status");
}}
"""
