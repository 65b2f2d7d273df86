"""Plant FMUs the tests build from C: the engine's two-mass plant (eq. 1) stepped by the engine's
own exact ZOH matrices, and the same drive with shaft backlash (a dead zone of the twist angle)
integrated by fixed-step RK4. FMI 2.0 co-simulation, source code only: fmpy builds them.

Variables: inputs ``me`` [0], ``mL`` [1] (p.u.); outputs ``w1`` [2], ``w2`` [3], ``ms`` [4];
the backlash plant's parameter ``backlash`` [5] (half-width of the dead zone of the twist
angle ``theta = integral of (w1 - w2)``, in p.u.·s; ``ms = dz(theta)/Tc``).
"""

from __future__ import annotations

import hashlib
import tempfile
import uuid
import zipfile
from pathlib import Path

from drivetune.engine import Plant
from drivetune.engine.discretize import plant_matrices, zoh
from drivetune.export.archive import zip_files
from drivetune.export.fmi import build_binary

#: RK4 steps per communication step of the backlash plant.
SUBSTEPS = 50

_SIGNATURES = {
    "fmi2GetInteger": "const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]",
    "fmi2GetBoolean": "const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]",
    "fmi2GetString": "const fmi2ValueReference vr[], size_t nvr, fmi2String value[]",
    "fmi2SetInteger": "const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]",
    "fmi2SetBoolean": "const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]",
    "fmi2SetString": "const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]",
    "fmi2GetFMUstate": "fmi2FMUstate *s",
    "fmi2SetFMUstate": "fmi2FMUstate s",
    "fmi2FreeFMUstate": "fmi2FMUstate *s",
    "fmi2SerializedFMUstateSize": "fmi2FMUstate s, size_t *n",
    "fmi2SerializeFMUstate": "fmi2FMUstate s, fmi2Byte b[], size_t n",
    "fmi2DeSerializeFMUstate": "const fmi2Byte b[], size_t n, fmi2FMUstate *s",
    "fmi2GetDirectionalDerivative": "const fmi2ValueReference p[], size_t np, "
    "const fmi2ValueReference q[], size_t nq, const fmi2Real r[], fmi2Real w[]",
    "fmi2SetRealInputDerivatives": "const fmi2ValueReference vr[], size_t nvr, "
    "const fmi2Integer order[], const fmi2Real value[]",
    "fmi2GetRealOutputDerivatives": "const fmi2ValueReference vr[], size_t nvr, "
    "const fmi2Integer order[], fmi2Real value[]",
    "fmi2CancelStep": "",
    "fmi2GetStatus": "const fmi2StatusKind s, fmi2Status *v",
    "fmi2GetRealStatus": "const fmi2StatusKind s, fmi2Real *v",
    "fmi2GetIntegerStatus": "const fmi2StatusKind s, fmi2Integer *v",
    "fmi2GetBooleanStatus": "const fmi2StatusKind s, fmi2Boolean *v",
    "fmi2GetStringStatus": "const fmi2StatusKind s, fmi2String *v",
}


def _stubs() -> str:
    out = []
    for name, args in _SIGNATURES.items():
        params = "fmi2Component c" + (f", {args}" if args else "")
        names = [a.split()[-1].strip("*[]") for a in args.split(",")] if args else []
        body = "".join(f"    (void){n};\n" for n in names)
        out.append(
            f"fmi2Status {name}({params})\n{{\n    (void)c;\n{body}    return fmi2Error;\n}}\n"
        )
    return "\n".join(out)


def _step_exact(plant: Plant, t2_scale: float, Ts: float) -> str:
    phi, gam = zoh(*plant_matrices(plant.T1, plant.T2(t2_scale), plant.Tc), Ts)
    rows = []
    for r in range(3):
        p, g = [repr(float(v)) for v in phi[r]], [repr(float(v)) for v in gam[r]]
        rows.append(
            f"    n[{r}] = {p[0]} * x[0] + {p[1]} * x[1] + {p[2]} * x[2] + {g[0]} * u[0]"
            f" + {g[1]} * u[1];"
        )
    return (
        "static void plant_step(Plant *m)\n{\n    const double *x = m->x, *u = m->u;\n"
        "    double n[3];\n" + "\n".join(rows) + "\n    m->x[0] = n[0]; m->x[1] = n[1]; "
        "m->x[2] = n[2];\n}\n"
        "static double shaft(const Plant *m) { return m->x[2]; }\n"
    )


def _step_backlash(plant: Plant, t2_scale: float, Ts: float) -> str:
    T1, T2, Tc = repr(plant.T1), repr(plant.T2(t2_scale)), repr(plant.Tc)
    h = repr(Ts / SUBSTEPS)
    return f"""static double dead_zone(double theta, double b)
{{
    if (theta > b) return theta - b;
    if (theta < -b) return theta + b;
    return 0.0;
}}
static void rhs(const Plant *m, const double *x, double *dx)
{{
    const double ms = dead_zone(x[2], m->backlash) / {Tc};
    dx[0] = (m->u[0] - ms) / {T1};
    dx[1] = (ms - m->u[1]) / {T2};
    dx[2] = x[0] - x[1];
}}
static void plant_step(Plant *m)
{{
    const double h = {h};
    int s, i;
    for (s = 0; s < {SUBSTEPS}; ++s) {{
        double k1[3], k2[3], k3[3], k4[3], y[3];
        rhs(m, m->x, k1);
        for (i = 0; i < 3; ++i) y[i] = m->x[i] + 0.5 * h * k1[i];
        rhs(m, y, k2);
        for (i = 0; i < 3; ++i) y[i] = m->x[i] + 0.5 * h * k2[i];
        rhs(m, y, k3);
        for (i = 0; i < 3; ++i) y[i] = m->x[i] + h * k3[i];
        rhs(m, y, k4);
        for (i = 0; i < 3; ++i) m->x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }}
}}
static double shaft(const Plant *m) {{ return dead_zone(m->x[2], m->backlash) / {Tc}; }}
"""


_SOURCE = """#include <stddef.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

#define GUID "{guid}"
#define TS {Ts}

typedef struct {{
    double x[3]; /* w1, w2, ms (exact) or theta (backlash) */
    double u[2]; /* me, mL */
    double backlash;
}} Plant;

{step}
const char *fmi2GetTypesPlatform(void) {{ return fmi2TypesPlatform; }}
const char *fmi2GetVersion(void) {{ return fmi2Version; }}
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String k[])
{{
    (void)c; (void)on; (void)n; (void)k;
    return fmi2OK;
}}
fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String loc,
                              const fmi2CallbackFunctions *f, fmi2Boolean vis, fmi2Boolean log)
{{
    Plant *m;
    (void)name; (void)loc; (void)f; (void)vis; (void)log;
    if (type != fmi2CoSimulation || guid == NULL || strcmp(guid, GUID) != 0) return NULL;
    m = (Plant *)calloc(1u, sizeof(Plant));
    return m;
}}
void fmi2FreeInstance(fmi2Component c) {{ free(c); }}
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean a, fmi2Real b, fmi2Real t0,
                               fmi2Boolean d, fmi2Real e)
{{
    (void)c; (void)a; (void)b; (void)t0; (void)d; (void)e;
    return fmi2OK;
}}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) {{ (void)c; return fmi2OK; }}
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {{ (void)c; return fmi2OK; }}
fmi2Status fmi2Terminate(fmi2Component c) {{ (void)c; return fmi2OK; }}
fmi2Status fmi2Reset(fmi2Component c) {{ memset(c, 0, sizeof(Plant)); return fmi2OK; }}
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{{
    const Plant *m = (const Plant *)c;
    size_t i;
    for (i = 0; i < n; ++i) {{
        switch (vr[i]) {{
        case 0: v[i] = m->u[0]; break;
        case 1: v[i] = m->u[1]; break;
        case 2: v[i] = m->x[0]; break;
        case 3: v[i] = m->x[1]; break;
        case 4: v[i] = shaft(m); break;
        case 5: v[i] = m->backlash; break;
        default: return fmi2Error;
        }}
    }}
    return fmi2OK;
}}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[])
{{
    Plant *m = (Plant *)c;
    size_t i;
    for (i = 0; i < n; ++i) {{
        if (vr[i] == 0 || vr[i] == 1) m->u[vr[i]] = v[i];
        else if (vr[i] == 5 && {has_backlash}) m->backlash = v[i];
        else return fmi2Error;
    }}
    return fmi2OK;
}}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no)
{{
    (void)t; (void)no;
    if (h < TS * (1.0 - 1e-9) || h > TS * (1.0 + 1e-9)) return fmi2Error;
    plant_step((Plant *)c);
    return fmi2OK;
}}
{stubs}"""

_VARIABLE = (
    '    <ScalarVariable name="{name}" valueReference="{vr}" causality="{causality}" '
    'variability="{variability}"{initial}><Real{start}/></ScalarVariable>'
)


def plant_fmu(
    path: Path, kind: str, *, plant: Plant | None = None, t2_scale: float = 1.0, Ts: float = 5e-4
) -> Path:
    """Write the ``kind`` (``"exact"`` or ``"backlash"``) plant FMU to ``path``."""
    plant = plant or Plant()
    step = (_step_exact if kind == "exact" else _step_backlash)(plant, t2_scale, Ts)
    identifier = f"two_mass_{kind}"
    guid = "{" + str(uuid.UUID(hashlib.sha256(step.encode()).hexdigest()[:32])) + "}"
    source = _SOURCE.format(
        guid=guid, Ts=repr(Ts), step=step, stubs=_stubs(), has_backlash=int(kind == "backlash")
    )
    variables = [
        ("me", 0, "input", "continuous", "", ' start="0.0"'),
        ("mL", 1, "input", "continuous", "", ' start="0.0"'),
        ("w1", 2, "output", "continuous", ' initial="exact"', ' start="0.0"'),
        ("w2", 3, "output", "continuous", ' initial="exact"', ' start="0.0"'),
        ("ms", 4, "output", "continuous", ' initial="exact"', ' start="0.0"'),
    ]
    if kind == "backlash":
        variables.append(("backlash", 5, "parameter", "fixed", ' initial="exact"', ' start="0.0"'))
    lines = [
        _VARIABLE.format(name=n, vr=vr, causality=c, variability=v, initial=i, start=s)
        for n, vr, c, v, i, s in variables
    ]
    description = f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{identifier}" guid="{guid}"
  variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="{identifier}" canHandleVariableCommunicationStepSize="false">
    <SourceFiles><File name="{identifier}.c"/></SourceFiles>
  </CoSimulation>
  <DefaultExperiment startTime="0.0" stepSize="{Ts!r}"/>
  <ModelVariables>
{chr(10).join(lines)}
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
      <Unknown index="5" dependencies=""/>
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
"""
    path.write_bytes(
        zip_files({"modelDescription.xml": description, f"sources/{identifier}.c": source})
    )
    return path


def with_binary(source_fmu: Path, path: Path) -> Path:
    """``source_fmu`` with its sources built by fmpy and the binary added under ``binaries/``,
    as FMUs exported by modelling tools ship (the verification then loads it as it is)."""
    with tempfile.TemporaryDirectory() as tmp:
        unzipdir = build_binary(source_fmu, Path(tmp))
        with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as archive:
            for file in sorted(p for p in unzipdir.rglob("*") if p.is_file()):
                archive.write(file, file.relative_to(unzipdir).as_posix())
    return path
