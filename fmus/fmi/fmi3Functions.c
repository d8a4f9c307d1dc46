/* FMI 3.0 co-simulation and (interfaces = ["cs", "me"]) Model Exchange API over the shared
 * instance (instance.h, exchange.h). Every function
 * of fmi3Functions.h is exported; the ones this layer does not support log an
 * error and return fmi3Error. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "exchange.h"

#define ALL_LIVE (ST_INSTANTIATED | ST_INITIALIZATION | ST_STEP | ST_EVENT | ST_CONTINUOUS | ST_TERMINATED | ST_ERROR)
#define GET_STATES (ST_INITIALIZATION | ST_STEP | ST_EVENT | ST_CONTINUOUS | ST_TERMINATED | ST_ERROR)
#define SET_STATES (ST_INSTANTIATED | ST_INITIALIZATION | ST_STEP | ST_EVENT | ST_CONTINUOUS)
#define INST ((Instance *)instance)
#define BEGIN(function, allowed)                                                       \
    if (!instance) return fmi3Error;                                                   \
    if (inst_check_state(INST, function, allowed) != STATUS_OK) return fmi3Error

typedef struct {
    fmi3LogMessageCallback log_message;
} Host3;

static void log_fmi3(Instance *inst, Status status, const char *category, const char *message) {
    const Host3 *host = (const Host3 *)inst->host;
    if (host && host->log_message) host->log_message(inst->host_env, (fmi3Status)status, category, message);
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories, const fmi3String categories[]) {
    BEGIN("fmi3SetDebugLogging", ALL_LIVE);
    if (nCategories > 0 && !categories) {
        inst_log(INST, STATUS_ERROR, "fmi3SetDebugLogging: NULL categories array.");
        return (fmi3Status)inst_fail(INST, STATUS_ERROR);
    }
    INST->logging_on = loggingOn;
    return fmi3OK;
}

/* Name and token of an instantiation: 0 when good, else logged through `tmp` and non-zero. */
static int bad_identity(Instance *tmp, const char *function, fmi3String instanceName, fmi3String instantiationToken) {
    if (!instanceName || !*instanceName) {
        inst_log(tmp, STATUS_ERROR, "%s: instanceName must be a non-empty string.", function);
        return 1;
    }
    if (!instantiationToken || strcmp(instantiationToken, INSTANTIATION_TOKEN) != 0) {
        inst_log(tmp, STATUS_ERROR, "%s: instantiationToken '%s' does not match %s's '%s'.", function,
                 instantiationToken ? instantiationToken : "(null)", MODEL_NAME, INSTANTIATION_TOKEN);
        return 1;
    }
    return 0;
}

/* The instance with its own copy of the host's callbacks, or NULL (logged through `tmp`). */
static Instance *allocate(Instance *tmp, const Host3 *tmp_host, const char *function, fmi3String instanceName,
                          fmi3Boolean loggingOn, int model_exchange) {
    Instance *inst = calloc(1, sizeof *inst);
    Host3 *host = malloc(sizeof *host);
    if (!inst || !host || !(inst->name = malloc(strlen(instanceName) + 1)) || inst_alloc(inst)) {
        if (inst) free(inst->name);
        free(inst);
        free(host);
        inst_log(tmp, STATUS_ERROR, "%s: out of memory.", function);
        return NULL;
    }
    strcpy(inst->name, instanceName);
    *host = *tmp_host;
    inst->log = log_fmi3;
    inst->host = host;
    inst->host_env = tmp->host_env;
    inst->logging_on = loggingOn;
    inst->model_exchange = model_exchange;
    inst_init(inst);
    return inst;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                         fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    Instance tmp = {0};
    Host3 tmp_host = {logMessage};
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    tmp.name = (char *)(instanceName ? instanceName : "?");
    tmp.log = log_fmi3;
    tmp.host = &tmp_host;
    tmp.host_env = instanceEnvironment;
    if (bad_identity(&tmp, "fmi3InstantiateCoSimulation", instanceName, instantiationToken)) return NULL;
    if (eventModeUsed) {
        inst_log(&tmp, STATUS_ERROR, "fmi3InstantiateCoSimulation: %s does not support Event Mode (hasEventMode=false).", MODEL_NAME);
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        inst_log(&tmp, STATUS_ERROR, "fmi3InstantiateCoSimulation: %s provides no intermediate variables.", MODEL_NAME);
        return NULL;
    }
    return allocate(&tmp, &tmp_host, "fmi3InstantiateCoSimulation", instanceName, loggingOn, 0);
}

static fmi3Instance refuse_instantiation(fmi3String instanceName, fmi3InstanceEnvironment env, fmi3LogMessageCallback logMessage, const char *kind) {
    if (logMessage) {
        char message[256];
        snprintf(message, sizeof message, "%s supports %s, not %s.", MODEL_NAME,
                 MODEL_EXCHANGE ? "co-simulation and Model Exchange" : "co-simulation only", kind);
        (void)instanceName;
        logMessage(env, fmi3Error, "logStatusError", message);
    }
    return NULL;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                          fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
#if MODEL_EXCHANGE
    Instance tmp = {0};
    Host3 tmp_host = {logMessage};
    (void)resourcePath;
    (void)visible;
    tmp.name = (char *)(instanceName ? instanceName : "?");
    tmp.log = log_fmi3;
    tmp.host = &tmp_host;
    tmp.host_env = instanceEnvironment;
    if (bad_identity(&tmp, "fmi3InstantiateModelExchange", instanceName, instantiationToken)) return NULL;
    return allocate(&tmp, &tmp_host, "fmi3InstantiateModelExchange", instanceName, loggingOn, 1);
#else
    (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    return refuse_instantiation(instanceName, instanceEnvironment, logMessage, "model exchange");
#endif
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                               fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    return refuse_instantiation(instanceName, instanceEnvironment, logMessage, "scheduled execution");
}

void fmi3FreeInstance(fmi3Instance instance) {
    if (!instance) return;
    inst_release(INST);
    free(INST->name);
    free((void *)INST->host);
    free(instance);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    BEGIN("fmi3EnterInitializationMode", ST_INSTANTIATED);
    if (stopTimeDefined && !(stopTime >= startTime)) {
        inst_log(INST, STATUS_ERROR, "fmi3EnterInitializationMode: stopTime %g is before startTime %g.", stopTime, startTime);
        return (fmi3Status)inst_fail(INST, STATUS_ERROR);
    }
    return (fmi3Status)inst_enter_initialization(INST, startTime);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    BEGIN("fmi3ExitInitializationMode", ST_INITIALIZATION);
    return (fmi3Status)inst_exit_initialization(INST);
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    BEGIN("fmi3Terminate", ST_STEP | ST_EVENT | ST_CONTINUOUS);
    return (fmi3Status)inst_terminate(INST);
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    BEGIN("fmi3Reset", ALL_LIVE);
    inst_init(INST);
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[], size_t nValues) {
    if (!instance) return fmi3Error;
    return (fmi3Status)inst_get(INST, "fmi3GetFloat64", VT_REAL, vr, nvr, values, NULL, nValues, 1);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 values[], size_t nValues) {
    if (!instance) return fmi3Error;
    return (fmi3Status)inst_set(INST, "fmi3SetFloat64", VT_REAL, vr, nvr, values, NULL, nValues, 1);
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Int32 values[], size_t nValues) {
    if (!instance) return fmi3Error;
    return (fmi3Status)inst_get(INST, "fmi3GetInt32", VT_INTEGER, vr, nvr, NULL, values, nValues, 1);
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 values[], size_t nValues) {
    if (!instance) return fmi3Error;
    return (fmi3Status)inst_set(INST, "fmi3SetInt32", VT_INTEGER, vr, nvr, NULL, values, nValues, 1);
}

/* The variable types no model here declares: n = 0 succeeds, anything else is an error. */
#define NO_SUCH_TYPE(T, CT)                                                                                              \
    fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, CT values[], size_t nValues) { \
        (void)values; (void)nValues;                                                                                       \
        BEGIN("fmi3Get" #T, GET_STATES);                                                                                   \
        return (fmi3Status)inst_no_such_type(INST, "fmi3Get" #T, #T, vr, nvr);                                             \
    }                                                                                                                      \
    fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const CT values[], size_t nValues) { \
        (void)values; (void)nValues;                                                                                       \
        BEGIN("fmi3Set" #T, SET_STATES);                                                                                   \
        return (fmi3Status)inst_no_such_type(INST, "fmi3Set" #T, #T, vr, nvr);                                             \
    }

NO_SUCH_TYPE(Float32, fmi3Float32)
NO_SUCH_TYPE(Int8, fmi3Int8)
NO_SUCH_TYPE(UInt8, fmi3UInt8)
NO_SUCH_TYPE(Int16, fmi3Int16)
NO_SUCH_TYPE(UInt16, fmi3UInt16)
NO_SUCH_TYPE(UInt32, fmi3UInt32)
NO_SUCH_TYPE(Int64, fmi3Int64)
NO_SUCH_TYPE(UInt64, fmi3UInt64)
NO_SUCH_TYPE(Boolean, fmi3Boolean)
NO_SUCH_TYPE(String, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)valueSizes; (void)values; (void)nValues;
    BEGIN("fmi3GetBinary", GET_STATES);
    return (fmi3Status)inst_no_such_type(INST, "fmi3GetBinary", "Binary", vr, nvr);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    (void)valueSizes; (void)values; (void)nValues;
    BEGIN("fmi3SetBinary", SET_STATES);
    return (fmi3Status)inst_no_such_type(INST, "fmi3SetBinary", "Binary", vr, nvr);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[]) {
    (void)values;
    BEGIN("fmi3GetClock", GET_STATES);
    return (fmi3Status)inst_no_such_type(INST, "fmi3GetClock", "Clock", vr, nvr);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[]) {
    (void)values;
    BEGIN("fmi3SetClock", SET_STATES);
    return (fmi3Status)inst_no_such_type(INST, "fmi3SetClock", "Clock", vr, nvr);
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    Status s;
    (void)noSetFMUStatePriorToCurrentPoint;
    BEGIN("fmi3DoStep", ST_STEP);
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime) {
        inst_log(INST, STATUS_ERROR, "fmi3DoStep: NULL output argument.");
        return (fmi3Status)inst_fail(INST, STATUS_ERROR);
    }
    s = inst_do_step(INST, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = INST->time;
    return (fmi3Status)s;
}

/* Not supported: capability flags are false in modelDescription.xml. */
#define UNSUPPORTED(function)                                  \
    if (!instance) return fmi3Error;                           \
    return (fmi3Status)inst_unsupported(INST, function)

#if MODEL_EXCHANGE
#define ME_CALL(call)                    \
    if (!instance) return fmi3Error;     \
    return (fmi3Status)(call)
/* FMI 3.0 (and the Reference FMUs): fmi3EnterEventMode only from Continuous-Time Mode (Step Mode is
 * for co-simulation with eventModeUsed, refused at instantiation); in Event Mode it is an error.
 * fmi3GetNominalsOfContinuousStates: from Initialization Mode on, not in Instantiated.
 * fmi3SetTime stays allowed in Event Mode too, as in the Reference FMUs (psmc's own Model
 * Exchange master sets the event's time there). The Error state here is FMI 3's Terminated
 * after an error: the same calls are allowed. */
#define FMI3_NOMINAL_STATES (ST_INITIALIZATION | ST_EVENT | ST_CONTINUOUS | ST_TERMINATED | ST_ERROR)
fmi3Status fmi3EnterEventMode(fmi3Instance instance) { ME_CALL(inst_me_enter_event_mode(INST, "fmi3EnterEventMode", ST_CONTINUOUS)); }
#else
fmi3Status fmi3EnterEventMode(fmi3Instance instance) { UNSUPPORTED("fmi3EnterEventMode"); }
#endif
fmi3Status fmi3EnterStepMode(fmi3Instance instance) { UNSUPPORTED("fmi3EnterStepMode"); }
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference vr, size_t *n) { (void)vr; (void)n; UNSUPPORTED("fmi3GetNumberOfVariableDependencies"); }
fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent, size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[], size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t nDependencies) {
    (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
    (void)dependencyKinds; (void)nDependencies;
    UNSUPPORTED("fmi3GetVariableDependencies");
}
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *s) {
    if (!instance) return fmi3Error;
    return (fmi3Status)inst_get_fmu_state(INST, "fmi3GetFMUState", s);
}
fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState s) {
    if (!instance) return fmi3Error;
    return (fmi3Status)inst_set_fmu_state(INST, "fmi3SetFMUState", s);
}
fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *s) {
    if (!instance) return fmi3Error;
    return (fmi3Status)inst_free_fmu_state(INST, "fmi3FreeFMUState", s);
}
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState s, size_t *n) {
    (void)s;
    if (!instance) return fmi3Error;
    return (fmi3Status)inst_fmu_state_size(INST, "fmi3SerializedFMUStateSize", n);
}
fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState s, fmi3Byte b[], size_t n) {
    if (!instance) return fmi3Error;
    return (fmi3Status)inst_serialize_fmu_state(INST, "fmi3SerializeFMUState", s, (unsigned char *)b, n);
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte b[], size_t n, fmi3FMUState *s) {
    if (!instance) return fmi3Error;
    return (fmi3Status)inst_deserialize_fmu_state(INST, "fmi3DeserializeFMUState", (const unsigned char *)b, n, s);
}
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference u[], size_t nu, const fmi3ValueReference k[], size_t nk,
                                        const fmi3Float64 seed[], size_t ns, fmi3Float64 sens[], size_t nsens) {
    (void)u; (void)nu; (void)k; (void)nk; (void)seed; (void)ns; (void)sens; (void)nsens;
    UNSUPPORTED("fmi3GetDirectionalDerivative");
}
fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference u[], size_t nu, const fmi3ValueReference k[], size_t nk,
                                    const fmi3Float64 seed[], size_t ns, fmi3Float64 sens[], size_t nsens) {
    (void)u; (void)nu; (void)k; (void)nk; (void)seed; (void)ns; (void)sens; (void)nsens;
    UNSUPPORTED("fmi3GetAdjointDerivative");
}
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) { UNSUPPORTED("fmi3EnterConfigurationMode"); }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) { UNSUPPORTED("fmi3ExitConfigurationMode"); }
fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Float64 i[], fmi3IntervalQualifier q[]) { (void)vr; (void)n; (void)i; (void)q; UNSUPPORTED("fmi3GetIntervalDecimal"); }
fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3UInt64 c[], fmi3UInt64 r[], fmi3IntervalQualifier q[]) { (void)vr; (void)n; (void)c; (void)r; (void)q; UNSUPPORTED("fmi3GetIntervalFraction"); }
fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Float64 s[]) { (void)vr; (void)n; (void)s; UNSUPPORTED("fmi3GetShiftDecimal"); }
fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3UInt64 c[], fmi3UInt64 r[]) { (void)vr; (void)n; (void)c; (void)r; UNSUPPORTED("fmi3GetShiftFraction"); }
fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Float64 i[]) { (void)vr; (void)n; (void)i; UNSUPPORTED("fmi3SetIntervalDecimal"); }
fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 c[], const fmi3UInt64 r[]) { (void)vr; (void)n; (void)c; (void)r; UNSUPPORTED("fmi3SetIntervalFraction"); }
fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Float64 s[]) { (void)vr; (void)n; (void)s; UNSUPPORTED("fmi3SetShiftDecimal"); }
fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 c[], const fmi3UInt64 r[]) { (void)vr; (void)n; (void)c; (void)r; UNSUPPORTED("fmi3SetShiftFraction"); }
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) { UNSUPPORTED("fmi3EvaluateDiscreteStates"); }
#if MODEL_EXCHANGE
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate, fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsChanged, fmi3Boolean *valuesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    double next = INFINITY;
    Status s;
    if (!instance) return fmi3Error;
    if (inst_me_begin(INST, "fmi3UpdateDiscreteStates", ST_EVENT) != STATUS_OK) return fmi3Error;
    if (!discreteStatesNeedUpdate || !terminateSimulation || !nominalsChanged || !valuesChanged || !nextEventTimeDefined || !nextEventTime) {
        inst_log(INST, STATUS_ERROR, "fmi3UpdateDiscreteStates: NULL output argument.");
        return (fmi3Status)inst_fail(INST, STATUS_ERROR);
    }
    s = inst_me_update_discrete(INST, "fmi3UpdateDiscreteStates", &next);
    *discreteStatesNeedUpdate = *terminateSimulation = *nominalsChanged = *valuesChanged = fmi3False;
    *nextEventTimeDefined = isfinite(next) ? fmi3True : fmi3False;
    *nextEventTime = isfinite(next) ? next : 0.0;
    return (fmi3Status)s;
}
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) { ME_CALL(inst_me_enter_continuous(INST, "fmi3EnterContinuousTimeMode")); }
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean n, fmi3Boolean *e, fmi3Boolean *t) {
    Status s;
    (void)n;
    if (!instance) return fmi3Error;
    s = inst_me_completed_step(INST, "fmi3CompletedIntegratorStep", e, t);
    if (s == STATUS_OK) *e = *t = fmi3False;
    return (fmi3Status)s;
}
fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 t) { ME_CALL(inst_me_set_time(INST, "fmi3SetTime", t)); }
fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 x[], size_t n) { ME_CALL(inst_me_set_states(INST, "fmi3SetContinuousStates", x, n)); }
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 x[], size_t n) { ME_CALL(inst_me_get_derivatives(INST, "fmi3GetContinuousStateDerivatives", x, n)); }
fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 x[], size_t n) { ME_CALL(inst_me_get_event_indicators(INST, "fmi3GetEventIndicators", x, n)); }
fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t n) { ME_CALL(inst_me_get_states(INST, "fmi3GetContinuousStates", x, n)); }
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t n) { ME_CALL(inst_me_get_nominals(INST, "fmi3GetNominalsOfContinuousStates", x, n, FMI3_NOMINAL_STATES)); }
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *n) { ME_CALL(inst_me_count(INST, "fmi3GetNumberOfEventIndicators", n, N_EVENT_INDICATORS)); }
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *n) { ME_CALL(inst_me_count(INST, "fmi3GetNumberOfContinuousStates", n, N_STATES)); }
#else
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *a, fmi3Boolean *b, fmi3Boolean *c, fmi3Boolean *d, fmi3Boolean *e, fmi3Float64 *f) {
    (void)a; (void)b; (void)c; (void)d; (void)e; (void)f;
    UNSUPPORTED("fmi3UpdateDiscreteStates");
}
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) { UNSUPPORTED("fmi3EnterContinuousTimeMode"); }
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean n, fmi3Boolean *e, fmi3Boolean *t) { (void)n; (void)e; (void)t; UNSUPPORTED("fmi3CompletedIntegratorStep"); }
fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 t) { (void)t; UNSUPPORTED("fmi3SetTime"); }
fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 x[], size_t n) { (void)x; (void)n; UNSUPPORTED("fmi3SetContinuousStates"); }
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 x[], size_t n) { (void)x; (void)n; UNSUPPORTED("fmi3GetContinuousStateDerivatives"); }
fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 x[], size_t n) { (void)x; (void)n; UNSUPPORTED("fmi3GetEventIndicators"); }
fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t n) { (void)x; (void)n; UNSUPPORTED("fmi3GetContinuousStates"); }
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t n) { (void)x; (void)n; UNSUPPORTED("fmi3GetNominalsOfContinuousStates"); }
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *n) { (void)n; UNSUPPORTED("fmi3GetNumberOfEventIndicators"); }
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *n) { (void)n; UNSUPPORTED("fmi3GetNumberOfContinuousStates"); }
#endif
fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues) {
    (void)vr; (void)nvr; (void)orders; (void)values; (void)nValues;
    UNSUPPORTED("fmi3GetOutputDerivatives");
}
fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference, fmi3Float64 activationTime) {
    (void)clockReference; (void)activationTime;
    UNSUPPORTED("fmi3ActivateModelPartition");
}
