/* FMI 2.0 co-simulation and (for a component with interfaces = ["cs", "me"]) Model Exchange
 * API over the shared instance (instance.h, exchange.h). Every function of fmi2Functions.h is
 * exported; the ones this layer does not support log an error and return fmi2Error. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "exchange.h"

#define ALL_LIVE (ST_INSTANTIATED | ST_INITIALIZATION | ST_STEP | ST_EVENT | ST_CONTINUOUS | ST_TERMINATED | ST_ERROR)
#define INST ((Instance *)c)
#define BEGIN(function, allowed)                                                       \
    if (!c) return fmi2Error;                                                          \
    if (inst_check_state(INST, function, allowed) != STATUS_OK) return fmi2Error

/* The instance with its own copy of the host's callbacks (the Instance first: the
 * fmi2Component is a pointer to both). */
typedef struct {
    Instance inst;
    fmi2CallbackFunctions callbacks;
} Fmi2Instance;

static void log_fmi2(Instance *inst, Status status, const char *category, const char *message) {
    const fmi2CallbackFunctions *cb = (const fmi2CallbackFunctions *)inst->host;
    if (cb && cb->logger) cb->logger(cb->componentEnvironment, inst->name, (fmi2Status)status, category, message);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[]) {
    BEGIN("fmi2SetDebugLogging", ALL_LIVE);
    if (nCategories > 0 && !categories) {
        inst_log(INST, STATUS_ERROR, "fmi2SetDebugLogging: NULL categories array.");
        return (fmi2Status)inst_fail(INST, STATUS_ERROR);
    }
    INST->logging_on = loggingOn != fmi2False;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance tmp = {0}, *inst;
    Fmi2Instance *w;
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions || !functions->logger) return NULL;
    tmp.name = (char *)(instanceName ? instanceName : "?");
    tmp.log = log_fmi2;
    tmp.host = functions;
    if (!instanceName || !*instanceName) {
        inst_log(&tmp, STATUS_ERROR, "fmi2Instantiate: instanceName must be a non-empty string.");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation && !(MODEL_EXCHANGE && fmuType == fmi2ModelExchange)) {
        inst_log(&tmp, STATUS_ERROR, "fmi2Instantiate: %s supports %s only (fmuType %d).", MODEL_NAME,
                 MODEL_EXCHANGE ? "co-simulation and Model Exchange" : "co-simulation", (int)fmuType);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, INSTANTIATION_TOKEN) != 0) {
        inst_log(&tmp, STATUS_ERROR, "fmi2Instantiate: GUID '%s' does not match %s's '%s'.",
                 fmuGUID ? fmuGUID : "(null)", MODEL_NAME, INSTANTIATION_TOKEN);
        return NULL;
    }
    /* A copy of the callbacks: a host may pass a struct that does not outlive this call
     * (fmpy's container FMU does; a component logging later then called freed memory). */
    w = calloc(1, sizeof *w);
    inst = w ? &w->inst : NULL;
    if (!inst || !(inst->name = malloc(strlen(instanceName) + 1)) || inst_alloc(inst)) {
        if (inst) free(inst->name);
        free(w);
        inst_log(&tmp, STATUS_ERROR, "fmi2Instantiate: out of memory.");
        return NULL;
    }
    strcpy(inst->name, instanceName);
    w->callbacks = *functions;
    inst->log = log_fmi2;
    inst->host = &w->callbacks;
    inst->logging_on = loggingOn != fmi2False;
    inst->model_exchange = fmuType == fmi2ModelExchange;
    inst_init(inst);
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    if (!c) return;
    inst_release(INST);
    free(INST->name);
    free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    BEGIN("fmi2SetupExperiment", ST_INSTANTIATED);
    if (!isfinite(startTime)) { /* refused here, not only in fmi2EnterInitializationMode: no state holds it */
        inst_log(INST, STATUS_ERROR, "fmi2SetupExperiment: startTime must be finite, got %g.", startTime);
        return (fmi2Status)inst_fail(INST, STATUS_ERROR);
    }
    if (stopTimeDefined && !(stopTime >= startTime)) {
        inst_log(INST, STATUS_ERROR, "fmi2SetupExperiment: stopTime %g is before startTime %g.", stopTime, startTime);
        return (fmi2Status)inst_fail(INST, STATUS_ERROR);
    }
    INST->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    BEGIN("fmi2EnterInitializationMode", ST_INSTANTIATED);
    return (fmi2Status)inst_enter_initialization(INST, INST->time);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    BEGIN("fmi2ExitInitializationMode", ST_INITIALIZATION);
    return (fmi2Status)inst_exit_initialization(INST);
}

fmi2Status fmi2Terminate(fmi2Component c) {
    BEGIN("fmi2Terminate", ST_STEP | ST_EVENT | ST_CONTINUOUS);
    return (fmi2Status)inst_terminate(INST);
}

fmi2Status fmi2Reset(fmi2Component c) {
    BEGIN("fmi2Reset", ALL_LIVE);
    inst_init(INST);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    if (!c) return fmi2Error;
    return (fmi2Status)inst_get(INST, "fmi2GetReal", VT_REAL, vr, nvr, value, NULL, nvr, 0);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    if (!c) return fmi2Error;
    return (fmi2Status)inst_get(INST, "fmi2GetInteger", VT_INTEGER, vr, nvr, NULL, value, nvr, 0);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    (void)value;
    BEGIN("fmi2GetBoolean", ST_INITIALIZATION | ST_STEP | ST_EVENT | ST_CONTINUOUS | ST_TERMINATED | ST_ERROR);
    return (fmi2Status)inst_no_such_type(INST, "fmi2GetBoolean", "Boolean", vr, nvr);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)value;
    BEGIN("fmi2GetString", ST_INITIALIZATION | ST_STEP | ST_EVENT | ST_CONTINUOUS | ST_TERMINATED | ST_ERROR);
    return (fmi2Status)inst_no_such_type(INST, "fmi2GetString", "String", vr, nvr);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    if (!c) return fmi2Error;
    return (fmi2Status)inst_set(INST, "fmi2SetReal", VT_REAL, vr, nvr, value, NULL, nvr, 0);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    if (!c) return fmi2Error;
    return (fmi2Status)inst_set(INST, "fmi2SetInteger", VT_INTEGER, vr, nvr, NULL, value, nvr, 0);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    (void)value;
    BEGIN("fmi2SetBoolean", ST_INSTANTIATED | ST_INITIALIZATION | ST_STEP | ST_EVENT | ST_CONTINUOUS);
    return (fmi2Status)inst_no_such_type(INST, "fmi2SetBoolean", "Boolean", vr, nvr);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)value;
    BEGIN("fmi2SetString", ST_INSTANTIATED | ST_INITIALIZATION | ST_STEP | ST_EVENT | ST_CONTINUOUS);
    return (fmi2Status)inst_no_such_type(INST, "fmi2SetString", "String", vr, nvr);
}

/* Not supported (providesDirectionalDerivative, model exchange, input derivatives and
 * asynchronous steps are all false in modelDescription.xml). */
#define UNSUPPORTED(function)                                  \
    if (!c) return fmi2Error;                                  \
    return (fmi2Status)inst_unsupported(INST, function)

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    if (!c) return fmi2Error;
    return (fmi2Status)inst_get_fmu_state(INST, "fmi2GetFMUstate", s);
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    if (!c) return fmi2Error;
    return (fmi2Status)inst_set_fmu_state(INST, "fmi2SetFMUstate", s);
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    if (!c) return fmi2Error;
    return (fmi2Status)inst_free_fmu_state(INST, "fmi2FreeFMUstate", s);
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)s;
    if (!c) return fmi2Error;
    return (fmi2Status)inst_fmu_state_size(INST, "fmi2SerializedFMUstateSize", n);
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    if (!c) return fmi2Error;
    return (fmi2Status)inst_serialize_fmu_state(INST, "fmi2SerializeFMUstate", s, (unsigned char *)b, n);
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    if (!c) return fmi2Error;
    return (fmi2Status)inst_deserialize_fmu_state(INST, "fmi2DeSerializeFMUstate", (const unsigned char *)b, n, s);
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[], size_t nz, const fmi2Real du[], fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    UNSUPPORTED("fmi2GetDirectionalDerivative");
}
#if MODEL_EXCHANGE
#define FMI2_NOMINAL_STATES (ST_INSTANTIATED | ST_EVENT | ST_CONTINUOUS | ST_TERMINATED | ST_ERROR)
#define ME_CALL(call) \
    if (!c) return fmi2Error;  \
    return (fmi2Status)(call)

fmi2Status fmi2EnterEventMode(fmi2Component c) { ME_CALL(inst_me_enter_event_mode(INST, "fmi2EnterEventMode", ST_EVENT | ST_CONTINUOUS)); }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *e) {
    double next = INFINITY;
    Status s;
    if (!c) return fmi2Error;
    if (inst_me_begin(INST, "fmi2NewDiscreteStates", ST_EVENT) != STATUS_OK) return fmi2Error;
    if (!e) {
        inst_log(INST, STATUS_ERROR, "fmi2NewDiscreteStates: NULL eventInfo.");
        return (fmi2Status)inst_fail(INST, STATUS_ERROR);
    }
    s = inst_me_update_discrete(INST, "fmi2NewDiscreteStates", &next);
    e->newDiscreteStatesNeeded = fmi2False;
    e->terminateSimulation = fmi2False;
    e->nominalsOfContinuousStatesChanged = fmi2False;
    e->valuesOfContinuousStatesChanged = fmi2False;
    e->nextEventTimeDefined = isfinite(next) ? fmi2True : fmi2False;
    e->nextEventTime = isfinite(next) ? next : 0.0;
    return (fmi2Status)s;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { ME_CALL(inst_me_enter_continuous(INST, "fmi2EnterContinuousTimeMode")); }

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean n, fmi2Boolean *e, fmi2Boolean *t) {
    Status s;
    (void)n;
    if (!c) return fmi2Error;
    s = inst_me_completed_step(INST, "fmi2CompletedIntegratorStep", e, t);
    if (s == STATUS_OK) *e = *t = fmi2False;
    return (fmi2Status)s;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { ME_CALL(inst_me_set_time(INST, "fmi2SetTime", t)); }
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) { ME_CALL(inst_me_set_states(INST, "fmi2SetContinuousStates", x, nx)); }
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) { ME_CALL(inst_me_get_derivatives(INST, "fmi2GetDerivatives", dx, nx)); }
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) { ME_CALL(inst_me_get_event_indicators(INST, "fmi2GetEventIndicators", z, nz)); }
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) { ME_CALL(inst_me_get_states(INST, "fmi2GetContinuousStates", x, nx)); }
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) { ME_CALL(inst_me_get_nominals(INST, "fmi2GetNominalsOfContinuousStates", x, nx, FMI2_NOMINAL_STATES)); }
#else
fmi2Status fmi2EnterEventMode(fmi2Component c) { UNSUPPORTED("fmi2EnterEventMode"); }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *e) { (void)e; UNSUPPORTED("fmi2NewDiscreteStates"); }
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { UNSUPPORTED("fmi2EnterContinuousTimeMode"); }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean n, fmi2Boolean *e, fmi2Boolean *t) { (void)n; (void)e; (void)t; UNSUPPORTED("fmi2CompletedIntegratorStep"); }
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { (void)t; UNSUPPORTED("fmi2SetTime"); }
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) { (void)x; (void)nx; UNSUPPORTED("fmi2SetContinuousStates"); }
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) { (void)dx; (void)nx; UNSUPPORTED("fmi2GetDerivatives"); }
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) { (void)z; (void)nz; UNSUPPORTED("fmi2GetEventIndicators"); }
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) { (void)x; (void)nx; UNSUPPORTED("fmi2GetContinuousStates"); }
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) { (void)x; (void)nx; UNSUPPORTED("fmi2GetNominalsOfContinuousStates"); }
#endif
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    UNSUPPORTED("fmi2SetRealInputDerivatives");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    UNSUPPORTED("fmi2GetRealOutputDerivatives");
}
fmi2Status fmi2CancelStep(fmi2Component c) { UNSUPPORTED("fmi2CancelStep"); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) { (void)s; (void)v; UNSUPPORTED("fmi2GetStatus"); }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) { (void)s; (void)v; UNSUPPORTED("fmi2GetRealStatus"); }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) { (void)s; (void)v; UNSUPPORTED("fmi2GetIntegerStatus"); }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) { (void)s; (void)v; UNSUPPORTED("fmi2GetBooleanStatus"); }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) { (void)s; (void)v; UNSUPPORTED("fmi2GetStringStatus"); }

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    BEGIN("fmi2DoStep", ST_STEP);
    return (fmi2Status)inst_do_step(INST, "fmi2DoStep", currentCommunicationPoint, communicationStepSize);
}
