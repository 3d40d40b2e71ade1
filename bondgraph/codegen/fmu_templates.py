"""C source template of the FMI 2.0 FMUs written by :mod:`bondgraph.codegen.fmu`.

The template implements the whole FMI 2.0 C API for Model Exchange and Co-Simulation around
three generated functions (``model_rhs``, ``model_outputs``, ``model_jac`` from
:func:`bondgraph.codegen.cemit.emit_c`). Value references are laid out in blocks::

    [0, NX)            states x              [NX, 2 NX)        derivatives dx/dt
    [2 NX, +NU)        inputs u              [.., +NP)          parameters p
    [.., +NYV)         outputs (those that are not states themselves)

It compiles against the official headers (``-DBG_FMI2_OFFICIAL_HEADERS`` with the directory
holding ``fmi2Functions.h`` on the include path) or, without them, against the few declarations
written out below, so the sources in the FMU build anywhere with a C99 compiler and libm.
Placeholders are ``string.Template`` fields filled with numbers and generated C only.
"""

from __future__ import annotations

from string import Template

__all__ = ["FMU_C"]

FMU_C = Template(r"""$header
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef BG_FMI2_OFFICIAL_HEADERS
#include "fmi2Functions.h"
#else
/* The declarations of the FMI 2.0 standard headers that this file uses. */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
#define fmi2True 1
#define fmi2False 0
#define fmi2TypesPlatform "default"
#define fmi2Version "2.0"
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime,
               fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status,
                                   fmi2String, fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);
typedef struct {
    const fmi2CallbackLogger logger;
    const fmi2CallbackAllocateMemory allocateMemory;
    const fmi2CallbackFreeMemory freeMemory;
    const fmi2StepFinished stepFinished;
    const fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;
typedef struct {
    fmi2Boolean newDiscreteStatesNeeded;
    fmi2Boolean terminateSimulation;
    fmi2Boolean nominalsOfContinuousStatesChanged;
    fmi2Boolean valuesOfContinuousStatesChanged;
    fmi2Boolean nextEventTimeDefined;
    fmi2Real nextEventTime;
} fmi2EventInfo;
#if defined(_WIN32)
#define FMI2_Export __declspec(dllexport)
#else
#define FMI2_Export __attribute__((visibility("default")))
#endif
#endif

#define NX $nx
#define NU $nu
#define NP $np
#define NY $ny
#define NYV $nyv
#define VR_DX (NX)
#define VR_U (2 * NX)
#define VR_P (2 * NX + NU)
#define VR_Y (2 * NX + NU + NP)
#define N_VR (VR_Y + NYV)
#define DIM(n) ((n) > 0 ? (n) : 1)
#define NQ $nq
/* 1: q[NQ - 1] holds the status of the parameter-only factorisation of the implicit blocks */
#define Q_STATUS $q_status
/* the message of block failure status STATUS_BASE + k (the same text as the Python backends) */
#define STATUS_BASE $status_base
#define N_BLOCK_MSG $n_block_msg
static const char *const BLOCK_MSG[DIM(N_BLOCK_MSG)] = {$block_msgs};

static const char GUID[] = "$guid";
static const double X_START[DIM(NX)] = {$x_start};
static const double X_NOMINAL[DIM(NX)] = {$x_nominal};
static const double U_START[DIM(NU)] = {$u_start};
static const double P_START[DIM(NP)] = {$p_start};
static const int P_TUNABLE[DIM(NP)] = {$p_tunable};
static const int Y_INDEX[DIM(NYV)] = {$y_index};
/* largest internal RK4 step of fmi2DoStep [s]; 0: one step per communication step */
static const double CS_MAX_STEP = $cs_max_step;

$functions

typedef enum { M_INSTANTIATED, M_INIT, M_EVENT, M_CONT, M_STEP, M_TERMINATED, M_ERROR } Mode;

typedef struct {           /* what an FMU state snapshot holds */
    double time;
    double x[DIM(NX)];
    double u[DIM(NU)];
    double p[DIM(NP)];
    Mode mode;
} Data;

typedef struct {
    Data d;
    double dx[DIM(NX)];
    double y[DIM(NY)];
    double q[NQ];          /* parameter-only terms and block factors, per parameter set */
    int dirty;
    int qdirty;
    fmi2Type type;
    int logging;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    char name[128];
} Instance;

static void say(const Instance *m, fmi2Status st, const char *fmt, ...)
{
    char buf[512];
    va_list ap;
    if (m->logger == NULL || (st == fmi2OK && !m->logging)) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    m->logger(m->env, m->name, st, st == fmi2OK ? "logAll" : "logStatusError", "%s", buf);
}

static fmi2Status fail(Instance *m, const char *fn, const char *what, long k)
{
    say(m, fmi2Error, "%s: %s (value reference %ld)", fn, what, k);
    return fmi2Error;
}

static void start_values(Instance *m)
{
    int i;
    m->d.time = 0.0;
    for (i = 0; i < DIM(NX); i++) m->d.x[i] = X_START[i];
    for (i = 0; i < DIM(NU); i++) m->d.u[i] = U_START[i];
    for (i = 0; i < DIM(NP); i++) m->d.p[i] = P_START[i];
    m->d.mode = M_INSTANTIATED;
    m->dirty = 1;
    m->qdirty = 1;
}

/* q[] of the current parameters (factored once per parameter set); nonzero status when a
   block matrix is singular at these parameter values */
static int prepare(Instance *m)
{
    if (m->qdirty) {
        model_pre(m->d.p, m->q);
        m->qdirty = 0;
    }
    return Q_STATUS ? (int)m->q[NQ - 1] : 0;
}

static const char *block_failure(int st)
{
    if (st >= STATUS_BASE && st - STATUS_BASE < N_BLOCK_MSG) return BLOCK_MSG[st - STATUS_BASE];
    return "the generated code failed";
}

/* the derivatives and outputs at the current point; fmi2Error (logged, naming the loops)
   when an implicit block cannot be solved */
static fmi2Status refresh(Instance *m, const char *fn)
{
    int st;
    if (!m->dirty) return fmi2OK;
    st = prepare(m);
    if (st == 0) st = model_rhs_q(m->d.x, m->d.u, m->d.p, m->q, m->dx);
    if (st == 0) st = model_outputs_q(m->d.x, m->d.u, m->d.p, m->q, m->y);
    if (st) {
        say(m, fmi2Error, "%s: %s, at t=%g (status %d); check the parameter values and the "
            "inputs", fn, block_failure(st), m->d.time, st);
        return fmi2Error;
    }
    m->dirty = 0;
    return fmi2OK;
}

static int before_init(const Instance *m)
{
    return m->d.mode == M_INSTANTIATED || m->d.mode == M_INIT;
}

/* ------------------------------------------------------------------ common functions */
FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn,
                                           size_t nCategories, const fmi2String categories[])
{
    (void)nCategories; (void)categories;
    ((Instance *)c)->logging = loggingOn;
    return fmi2OK;
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                          fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                          const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn)
{
    Instance *m;
    (void)fmuResourceLocation; (void)visible;
    if (fmuGUID == NULL || strcmp(fmuGUID, GUID) != 0) {
        if (functions != NULL && functions->logger != NULL)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                              "logStatusError", "%s", "fmi2Instantiate: the GUID does not match "
                              "this binary; use the modelDescription.xml of the same FMU");
        return NULL;
    }
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) return NULL;
    m = (Instance *)calloc(1, sizeof *m);
    if (m == NULL) return NULL;
    m->type = fmuType;
    m->logging = loggingOn;
    if (functions != NULL) {
        m->logger = functions->logger;
        m->env = functions->componentEnvironment;
    }
    if (instanceName != NULL) strncpy(m->name, instanceName, sizeof m->name - 1);
    start_values(m);
    say(m, fmi2OK, "instantiated");
    return m;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c) { free(c); }

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                                           fmi2Real tolerance, fmi2Real startTime,
                                           fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    ((Instance *)c)->d.time = startTime;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    ((Instance *)c)->d.mode = M_INIT;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Instance *m = (Instance *)c;
    m->d.mode = m->type == fmi2ModelExchange ? M_EVENT : M_STEP;
    m->dirty = 1;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c)
{
    ((Instance *)c)->d.mode = M_TERMINATED;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c)
{
    start_values((Instance *)c);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   fmi2Real value[])
{
    Instance *m = (Instance *)c;
    size_t i;
    for (i = 0; i < nvr; i++) {
        long k = (long)vr[i];
        if (k < NX) value[i] = m->d.x[k];
        else if (k < VR_U) {
            if (refresh(m, "fmi2GetReal") != fmi2OK) return fmi2Error;
            value[i] = m->dx[k - VR_DX];
        }
        else if (k < VR_P) value[i] = m->d.u[k - VR_U];
        else if (k < VR_Y) value[i] = m->d.p[k - VR_P];
        else if (k < N_VR) {
            if (refresh(m, "fmi2GetReal") != fmi2OK) return fmi2Error;
            value[i] = m->y[Y_INDEX[k - VR_Y]];
        }
        else return fail(m, "fmi2GetReal", "unknown value reference", k);
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   const fmi2Real value[])
{
    Instance *m = (Instance *)c;
    size_t i;
    for (i = 0; i < nvr; i++) {
        long k = (long)vr[i];
        if (k < NX) {
            if (!before_init(m))
                return fail(m, "fmi2SetReal", "a state can be set only before "
                            "fmi2ExitInitializationMode (Model Exchange: use "
                            "fmi2SetContinuousStates)", k);
            m->d.x[k] = value[i];
        } else if (k < VR_U) {
            return fail(m, "fmi2SetReal", "a derivative is computed, it cannot be set", k);
        } else if (k < VR_P) {
            m->d.u[k - VR_U] = value[i];
        } else if (k < VR_Y) {
            if (!P_TUNABLE[k - VR_P] && !before_init(m))
                return fail(m, "fmi2SetReal", "a fixed parameter can be set only before "
                            "fmi2ExitInitializationMode (export it as tunable to change it "
                            "later)", k);
            m->d.p[k - VR_P] = value[i];
            m->qdirty = 1;
        } else if (k < N_VR) {
            return fail(m, "fmi2SetReal", "an output is computed, it cannot be set", k);
        } else {
            return fail(m, "fmi2SetReal", "unknown value reference", k);
        }
    }
    m->dirty = 1;
    return fmi2OK;
}

#define NO_VARIABLES(fn, kind)                                                         \
    if (nvr > 0) { say((Instance *)c, fmi2Error, "%s: this FMU has no " kind " variables", \
                       fn); return fmi2Error; }                                         \
    (void)vr; (void)value; return fmi2OK;

FMI2_Export fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t nvr, fmi2Integer value[])
{ NO_VARIABLES("fmi2GetInteger", "Integer") }
FMI2_Export fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t nvr, const fmi2Integer value[])
{ NO_VARIABLES("fmi2SetInteger", "Integer") }
FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t nvr, fmi2Boolean value[])
{ NO_VARIABLES("fmi2GetBoolean", "Boolean") }
FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t nvr, const fmi2Boolean value[])
{ NO_VARIABLES("fmi2SetBoolean", "Boolean") }
FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[],
                                     size_t nvr, fmi2String value[])
{ NO_VARIABLES("fmi2GetString", "String") }
FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[],
                                     size_t nvr, const fmi2String value[])
{ NO_VARIABLES("fmi2SetString", "String") }

/* ------------------------------------------------------------------ FMU state */
FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    Data *s = (Data *)*FMUstate;
    if (s == NULL) s = (Data *)malloc(sizeof *s);
    if (s == NULL) return fmi2Error;
    *s = ((Instance *)c)->d;
    *FMUstate = s;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    Instance *m = (Instance *)c;
    if (FMUstate == NULL) return fail(m, "fmi2SetFMUstate", "no state given", 0);
    m->d = *(const Data *)FMUstate;
    m->dirty = 1;
    m->qdirty = 1;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    (void)c;
    free(*FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate,
                                                  size_t *size)
{
    (void)c; (void)FMUstate;
    *size = sizeof(Data);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                             fmi2Byte serializedState[], size_t size)
{
    if (size < sizeof(Data))
        return fail((Instance *)c, "fmi2SerializeFMUstate", "buffer too small", (long)size);
    memcpy(serializedState, FMUstate, sizeof(Data));
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c,
                                               const fmi2Byte serializedState[], size_t size,
                                               fmi2FMUstate *FMUstate)
{
    Data *s;
    if (size != sizeof(Data))
        return fail((Instance *)c, "fmi2DeSerializeFMUstate", "size does not match this FMU",
                    (long)size);
    s = (Data *)malloc(sizeof *s);
    if (s == NULL) return fmi2Error;
    memcpy(s, serializedState, sizeof *s);
    *FMUstate = s;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c,
        const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
        const fmi2ValueReference vKnown_ref[], size_t nKnown,
        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown;
    (void)dvUnknown;
    say((Instance *)c, fmi2Error, "fmi2GetDirectionalDerivative is not provided");
    return fmi2Error;
}

/* ------------------------------------------------------------------ Model Exchange */
FMI2_Export fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    ((Instance *)c)->d.mode = M_EVENT;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    (void)c;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    ((Instance *)c)->d.mode = M_CONT;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2CompletedIntegratorStep(fmi2Component c,
        fmi2Boolean noSetFMUStatePriorToCurrentPoint, fmi2Boolean *enterEventMode,
        fmi2Boolean *terminateSimulation)
{
    (void)c; (void)noSetFMUStatePriorToCurrentPoint;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    ((Instance *)c)->d.time = time;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    Instance *m = (Instance *)c;
    size_t i;
    if (nx != (size_t)NX) return fail(m, "fmi2SetContinuousStates", "wrong nx", (long)nx);
    for (i = 0; i < nx; i++) m->d.x[i] = x[i];
    m->dirty = 1;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    Instance *m = (Instance *)c;
    size_t i;
    if (nx != (size_t)NX) return fail(m, "fmi2GetDerivatives", "wrong nx", (long)nx);
    if (refresh(m, "fmi2GetDerivatives") != fmi2OK) return fmi2Error;
    for (i = 0; i < nx; i++) derivatives[i] = m->dx[i];
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[],
                                              size_t ni)
{
    (void)eventIndicators;
    if (ni != 0) return fail((Instance *)c, "fmi2GetEventIndicators", "this FMU has no event "
                             "indicators", (long)ni);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    Instance *m = (Instance *)c;
    size_t i;
    if (nx != (size_t)NX) return fail(m, "fmi2GetContinuousStates", "wrong nx", (long)nx);
    for (i = 0; i < nx; i++) x[i] = m->d.x[i];
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[],
                                                         size_t nx)
{
    size_t i;
    if (nx != (size_t)NX) return fail((Instance *)c, "fmi2GetNominalsOfContinuousStates",
                                      "wrong nx", (long)nx);
    for (i = 0; i < nx; i++) x_nominal[i] = X_NOMINAL[i];
    return fmi2OK;
}

/* ------------------------------------------------------------------ Co-Simulation */
/* one RK4 step; nonzero status (x unchanged) when an implicit block cannot be solved */
static int rk4(Instance *m, double h)
{
    double k1[DIM(NX)], k2[DIM(NX)], k3[DIM(NX)], k4[DIM(NX)], xt[DIM(NX)];
    const double h2 = h / 2.0, h6 = h / 6.0;
    double *x = m->d.x;
    const double *q = m->q;
    int i, st = prepare(m);
    if (st == 0) st = model_rhs_q(x, m->d.u, m->d.p, q, k1);
    if (st) return st;
    for (i = 0; i < NX; i++) xt[i] = x[i] + h2 * k1[i];
    if ((st = model_rhs_q(xt, m->d.u, m->d.p, q, k2)) != 0) return st;
    for (i = 0; i < NX; i++) xt[i] = x[i] + h2 * k2[i];
    if ((st = model_rhs_q(xt, m->d.u, m->d.p, q, k3)) != 0) return st;
    for (i = 0; i < NX; i++) xt[i] = x[i] + h * k3[i];
    if ((st = model_rhs_q(xt, m->d.u, m->d.p, q, k4)) != 0) return st;
    for (i = 0; i < NX; i++) x[i] = x[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    return 0;
}

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c,
        const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[],
        const fmi2Real value[])
{
    (void)vr; (void)order; (void)value;
    if (nvr == 0) return fmi2OK;
    say((Instance *)c, fmi2Error, "fmi2SetRealInputDerivatives: inputs are held constant over "
        "a communication step (canInterpolateInputs=false)");
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c,
        const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)order; (void)value;
    if (nvr == 0) return fmi2OK;
    say((Instance *)c, fmi2Error, "fmi2GetRealOutputDerivatives: not provided "
        "(maxOutputDerivativeOrder=0)");
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                                  fmi2Real communicationStepSize,
                                  fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    Instance *m = (Instance *)c;
    int n = 1, k, i;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!(communicationStepSize >= 0.0)) {
        say(m, fmi2Error, "fmi2DoStep: the communication step %g is negative",
            communicationStepSize);
        return fmi2Error;
    }
    if (CS_MAX_STEP > 0.0) {
        n = (int)ceil(communicationStepSize / CS_MAX_STEP - 1e-9);
        if (n < 1) n = 1;
    }
    if (communicationStepSize > 0.0)
        for (k = 0; k < n; k++) {
            const int st = rk4(m, communicationStepSize / n);
            if (st) {
                m->d.mode = M_ERROR;
                m->dirty = 1;
                say(m, fmi2Error, "fmi2DoStep: %s, at t=%g (status %d); check the parameter "
                    "values and the inputs", block_failure(st),
                    currentCommunicationPoint + k * communicationStepSize / n, st);
                return fmi2Error;
            }
        }
    m->d.time = currentCommunicationPoint + communicationStepSize;
    m->dirty = 1;
    for (i = 0; i < NX; i++)
        if (!isfinite(m->d.x[i])) {
            m->d.mode = M_ERROR;
            say(m, fmi2Error, "fmi2DoStep: state %d became non-finite at t=%g; use a smaller "
                "communication step or export with a smaller cs_max_step", i, m->d.time);
            return fmi2Error;
        }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c)
{
    say((Instance *)c, fmi2Error, "fmi2CancelStep: steps are never asynchronous");
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s; (void)value;
    say((Instance *)c, fmi2Discard, "fmi2GetStatus: steps are never asynchronous");
    return fmi2Discard;
}

FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s,
                                         fmi2Real *value)
{
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = ((Instance *)c)->d.time;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s,
                                            fmi2Integer *value)
{
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s,
                                            fmi2Boolean *value)
{
    (void)c;
    if (s != fmi2Terminated) return fmi2Discard;
    *value = fmi2False;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s,
                                           fmi2String *value)
{
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}
""")
