/* libFuzzer target: the input bytes drive a sequence of FMI 2.0 calls into one FMU,
 * linked statically from the FMU's own sources/ folder (see run.sh).
 *
 * Each operation is an opcode byte and its operands (fuzz_common.h). Two instance slots
 * hold up to three FMU states each, so instances are freed and re-instantiated, states
 * are got, set, reused, freed, serialized and deserialized (also from corrupted bytes and
 * with wrong sizes), and every function of fmi2Functions.h is called, in any order and in
 * any state, with any value reference, NaN, inf and huge values, zero, negative and huge
 * step sizes, wrong communication points and NULL arrays.
 *
 * The harness itself never calls with undefined behaviour: no freed instance or FMU
 * state is passed again, FMU states stay with the instance that made them and are freed
 * before it, and arrays are exactly as long as nvr (FMI 2 has one count for both arrays).
 * Invariants checked besides the sanitizers: statuses are fmi2Status values, a NULL
 * instance gives fmi2Error, valid instantiations succeed and invalid ones return NULL,
 * log messages hold no '%' (FMI 2 loggers take the message as a printf format). */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fuzz_common.h"

#define N_SLOTS 2
#define N_SNAPSHOTS 3

typedef struct {
    fmi2Component c;
    fmi2FMUstate states[N_SNAPSHOTS];
    double state_time[N_SNAPSHOTS]; /* the time each state was taken at, as far as known */
    double t;                    /* the instance's time, as far as the harness knows */
} Slot;

static Slot slots[N_SLOTS];
static unsigned char *serialized; /* the last successfully serialized state */
static size_t serialized_size, state_size;
static double serialized_time;
static int environment; /* its address is the componentEnvironment */

/* ------------------------------------------------------------ callbacks and checks */
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    char text[1024];
    va_list args;
    fuzz_require(env == &environment, "the logger gets the componentEnvironment");
    fuzz_require(name != NULL && category != NULL, "the logger gets an instance name and a category");
    fuzz_require(status >= fmi2OK && status <= fmi2Fatal, "the logged status is an fmi2Status");
    fuzz_check_message(message, 1);
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args); /* safe: fuzz_check_message found no '%' */
    va_end(args);
    fuzz_trace("  log %s [%s] %d: %s", name, category, (int)status, text);
}

static const fmi2CallbackFunctions CALLBACKS = {logger, calloc, free, NULL, &environment};
static const fmi2CallbackFunctions NO_LOGGER = {NULL, calloc, free, NULL, &environment};

static fmi2Status check(fmi2Component c, fmi2Status s, const char *function) {
    fuzz_allow_allocations();
    fuzz_trace("%s -> %d", function, (int)s);
    fuzz_require(s >= fmi2OK && s <= fmi2Fatal, "the status is an fmi2Status");
    fuzz_require(c != NULL || s == fmi2Error, "a NULL instance gives fmi2Error");
    return s;
}

#define CALL(c, function, ...) check((c), function(__VA_ARGS__), #function)

static Slot *slot(Input *in) { return &slots[in_u8(in) % N_SLOTS]; }

static size_t state_index(Input *in) { return in_u8(in) % N_SNAPSHOTS; }

/* Free the slot's states, then its instance. */
static void release(Slot *s) {
    for (size_t k = 0; k < N_SNAPSHOTS; k++) {
        if (!s->states[k]) continue;
        fuzz_require(CALL(s->c, fmi2FreeFMUstate, s->c, &s->states[k]) == fmi2OK, "a state can always be freed");
        fuzz_require(s->states[k] == NULL, "fmi2FreeFMUstate clears the pointer");
    }
    fmi2FreeInstance(s->c);
    memset(s, 0, sizeof *s);
}

/* ------------------------------------------------------------ life cycle */
static const char *guid(Input *in, char *buf, size_t cap) {
    uint8_t b = in_u8(in);
    if (b < 192) return INSTANTIATION_TOKEN;
    if (b < 208) return NULL;
    if (b < 224) { /* the token with one character changed */
        const size_t at = in_u8(in) % strlen(INSTANTIATION_TOKEN);
        snprintf(buf, cap, "%s", INSTANTIATION_TOKEN);
        buf[at] ^= (char)(in_u8(in) | 1);
        return buf;
    }
    return in_string(in, buf, cap, 0);
}

static const fmi2CallbackFunctions *callbacks(Input *in) {
    uint8_t b = in_u8(in);
    return b < 224 ? &CALLBACKS : b < 240 ? &NO_LOGGER : NULL;
}

static void op_instantiate(Input *in) {
    Slot *s = slot(in);
    char name_buf[48], guid_buf[64], res_buf[32];
    const char *name = in_string(in, name_buf, sizeof name_buf, 1), *token = guid(in, guid_buf, sizeof guid_buf);
    const uint8_t type_byte = in_u8(in);
    const fmi2Type type = type_byte < 224 ? fmi2CoSimulation : type_byte < 240 ? fmi2ModelExchange : (fmi2Type)type_byte;
    const char *resources = in_string(in, res_buf, sizeof res_buf, 1);
    const fmi2CallbackFunctions *cb = callbacks(in);
    const fmi2Boolean visible = (fmi2Boolean)in_u8(in) - 1, logging = (fmi2Boolean)in_u8(in) - 1;
    const int valid = name && *name && (type == fmi2CoSimulation || (MODEL_EXCHANGE && type == fmi2ModelExchange)) && token && !strcmp(token, INSTANTIATION_TOKEN)
                      && cb && cb->logger;
    uint8_t fail = in_u8(in);
    release(s);
    fuzz_fail_allocation(fail >= 224 ? fail % 3 : -1);
    s->c = fmi2Instantiate(name, type, token, resources, cb, visible, logging);
    fuzz_allow_allocations();
    fuzz_trace("fmi2Instantiate -> %p", s->c);
    fuzz_require(valid || s->c == NULL, "an invalid fmi2Instantiate returns NULL");
    fuzz_require(!valid || fail >= 224 || s->c != NULL, "a valid fmi2Instantiate returns an instance");
}

static void op_free_instance(Input *in) {
    Slot *s = slot(in);
    if (in_u8(in) < 16) fmi2FreeInstance(NULL);
    release(s);
}

static void op_debug_logging(Input *in) {
    Slot *s = slot(in);
    char bufs[3][16];
    const fmi2Boolean on = (fmi2Boolean)in_u8(in) - 1;
    const size_t n = in_count(in, 3);
    fmi2String *categories = in_array(in, n, sizeof *categories);
    for (size_t i = 0; categories && i < n; i++) categories[i] = in_string(in, bufs[i], sizeof bufs[i], 0);
    CALL(s->c, fmi2SetDebugLogging, s->c, on, n, categories);
    free(categories);
}

static void op_setup_experiment(Input *in) {
    Slot *s = slot(in);
    const fmi2Boolean tol_defined = in_bool(in), stop_defined = (fmi2Boolean)in_u8(in) - 1;
    const double tolerance = in_real(in, N_VARIABLES), start = in_time(in, 0.0);
    const double stop = start + in_real(in, N_VARIABLES);
    if (CALL(s->c, fmi2SetupExperiment, s->c, tol_defined, tolerance, start, stop_defined, stop) == fmi2OK) s->t = start;
}

static void op_enter_initialization(Input *in) {
    Slot *s = slot(in);
    CALL(s->c, fmi2EnterInitializationMode, s->c);
}

static void op_exit_initialization(Input *in) {
    Slot *s = slot(in);
    CALL(s->c, fmi2ExitInitializationMode, s->c);
}

static void op_terminate(Input *in) {
    Slot *s = slot(in);
    CALL(s->c, fmi2Terminate, s->c);
}

/* Setup, initialization and Step Mode in one operation: deeper sequences come sooner. */
static void op_start(Input *in) {
    Slot *s = slot(in);
    const double start = in_bool(in) ? 0.0 : in_time(in, 0.0);
    if (CALL(s->c, fmi2SetupExperiment, s->c, fmi2False, 0.0, start, fmi2False, 0.0) == fmi2OK) s->t = start;
    if (CALL(s->c, fmi2EnterInitializationMode, s->c) == fmi2OK) CALL(s->c, fmi2ExitInitializationMode, s->c);
}

static void op_reset(Input *in) {
    Slot *s = slot(in);
    if (CALL(s->c, fmi2Reset, s->c) == fmi2OK) s->t = 0.0;
}

static void op_do_step(Input *in) {
    Slot *s = slot(in);
    double now = s->t, point, h;
    if (in_u8(in) >= 192) { /* ask the FMU for its time first */
        const fmi2ValueReference vr = VR_time;
        if (CALL(s->c, fmi2GetReal, s->c, &vr, 1, &now) != fmi2OK) now = s->t;
    }
    point = in_time(in, now);
    h = in_step(in);
    if (CALL(s->c, fmi2DoStep, s->c, point, h, (fmi2Boolean)in_u8(in) - 1) == fmi2OK) s->t = point + h;
}

/* ------------------------------------------------------------ variables */
static void op_get_real(Input *in) {
    Slot *s = slot(in);
    const size_t n = in_count(in, MAX_ARRAY);
    unsigned *vrs = in_vrs(in, n);
    fmi2Real *values = in_array(in, n, sizeof *values);
    CALL(s->c, fmi2GetReal, s->c, vrs, n, values);
    free(vrs);
    free(values);
}

static void op_get_integer(Input *in) {
    Slot *s = slot(in);
    const size_t n = in_count(in, MAX_ARRAY);
    unsigned *vrs = in_vrs(in, n);
    fmi2Integer *values = in_array(in, n, sizeof *values);
    CALL(s->c, fmi2GetInteger, s->c, vrs, n, values);
    free(vrs);
    free(values);
}

static void op_get_boolean_string(Input *in) {
    Slot *s = slot(in);
    const int boolean = in_bool(in);
    const size_t n = in_count(in, MAX_ARRAY);
    unsigned *vrs = in_vrs(in, n);
    void *values = in_array(in, n, boolean ? sizeof(fmi2Boolean) : sizeof(fmi2String));
    if (boolean)
        CALL(s->c, fmi2GetBoolean, s->c, vrs, n, values);
    else
        CALL(s->c, fmi2GetString, s->c, vrs, n, values);
    free(vrs);
    free(values);
}

static void op_set_real(Input *in) {
    Slot *s = slot(in);
    const size_t n = in_count(in, MAX_ARRAY);
    unsigned *vrs = in_vrs(in, n);
    fmi2Real *values = in_array(in, n, sizeof *values);
    for (size_t i = 0; values && i < n; i++) values[i] = in_real(in, vrs ? vrs[i] : N_VARIABLES);
    CALL(s->c, fmi2SetReal, s->c, vrs, n, values);
    free(vrs);
    free(values);
}

static void op_set_integer(Input *in) {
    Slot *s = slot(in);
    const size_t n = in_count(in, MAX_ARRAY);
    unsigned *vrs = in_vrs(in, n);
    fmi2Integer *values = in_array(in, n, sizeof *values);
    for (size_t i = 0; values && i < n; i++) values[i] = in_int(in, vrs ? vrs[i] : N_VARIABLES);
    CALL(s->c, fmi2SetInteger, s->c, vrs, n, values);
    free(vrs);
    free(values);
}

static void op_set_boolean_string(Input *in) {
    Slot *s = slot(in);
    char bufs[MAX_ARRAY][8];
    const int boolean = in_bool(in);
    const size_t n = in_count(in, MAX_ARRAY);
    unsigned *vrs = in_vrs(in, n);
    fmi2Boolean *flags = boolean ? in_array(in, n, sizeof *flags) : NULL;
    fmi2String *strings = boolean ? NULL : in_array(in, n, sizeof *strings);
    for (size_t i = 0; flags && i < n; i++) flags[i] = (fmi2Boolean)in_u8(in) - 1;
    for (size_t i = 0; strings && i < n; i++) strings[i] = in_string(in, bufs[i], sizeof bufs[i], 0);
    if (boolean)
        CALL(s->c, fmi2SetBoolean, s->c, vrs, n, flags);
    else
        CALL(s->c, fmi2SetString, s->c, vrs, n, strings);
    free(vrs);
    free(flags);
    free(strings);
}

/* ------------------------------------------------------------ FMU state */
static void op_get_state(Input *in) {
    Slot *s = slot(in);
    const size_t k = state_index(in);
    fmi2FMUstate *where = in_u8(in) < 8 ? NULL : &s->states[k];
    fuzz_maybe_fail_allocation(in);
    if (CALL(s->c, fmi2GetFMUstate, s->c, where) != fmi2OK) return;
    fuzz_require(s->states[k] != NULL, "fmi2GetFMUstate gives a state");
    s->state_time[k] = s->t;
}

static void op_set_state(Input *in) {
    Slot *s = slot(in);
    const size_t k = state_index(in);
    if (CALL(s->c, fmi2SetFMUstate, s->c, s->states[k]) == fmi2OK) s->t = s->state_time[k];
}

static void op_free_state(Input *in) {
    Slot *s = slot(in);
    const size_t k = state_index(in);
    fmi2FMUstate *where = in_u8(in) < 8 ? NULL : &s->states[k];
    if (CALL(s->c, fmi2FreeFMUstate, s->c, where) == fmi2OK && where)
        fuzz_require(s->states[k] == NULL, "fmi2FreeFMUstate clears the pointer");
}

static void op_state_size(Input *in) {
    Slot *s = slot(in);
    const size_t k = state_index(in);
    size_t size = 0;
    if (CALL(s->c, fmi2SerializedFMUstateSize, s->c, s->states[k], in_u8(in) < 8 ? NULL : &size) != fmi2OK) return;
    fuzz_require(size > 0 && size < 1 << 20, "a plausible serialized size");
    state_size = size;
}

static void op_serialize(Input *in) {
    Slot *s = slot(in);
    const size_t k = state_index(in);
    size_t size = state_size;
    unsigned char *bytes;
    if (in_u8(in) < 128) CALL(s->c, fmi2SerializedFMUstateSize, s->c, s->states[k], &size); /* ask first */
    size = in_size_near(in, size);
    bytes = in_array(in, size, 1);
    if (CALL(s->c, fmi2SerializeFMUstate, s->c, s->states[k], (fmi2Byte *)bytes, size) == fmi2OK && bytes) {
        free(serialized);
        serialized = bytes;
        serialized_size = size;
        serialized_time = s->state_time[k];
        return;
    }
    free(bytes);
}

static void op_deserialize(Input *in) {
    Slot *s = slot(in);
    const size_t k = state_index(in);
    size_t size;
    unsigned char *bytes = in_state_bytes(in, serialized, serialized_size, &size);
    fmi2FMUstate *where = in_u8(in) < 8 ? NULL : &s->states[k];
    const int and_set = in_bool(in); /* then set the instance to it */
    fuzz_maybe_fail_allocation(in);
    if (CALL(s->c, fmi2DeSerializeFMUstate, s->c, (const fmi2Byte *)bytes, size, where) == fmi2OK) {
        fuzz_require(s->states[k] != NULL, "fmi2DeSerializeFMUstate gives a state");
        s->state_time[k] = serialized_time;
        if (and_set && CALL(s->c, fmi2SetFMUstate, s->c, s->states[k]) == fmi2OK) s->t = serialized_time;
    }
    free(bytes);
}

/* ------------------------------------------------------------ what the FMUs reject */
static void op_derivatives(Input *in) {
    Slot *s = slot(in);
    const size_t n = in_count(in, MAX_ARRAY), m = in_count(in, MAX_ARRAY);
    unsigned *vrs = in_vrs(in, n), *vrs2 = in_vrs(in, m);
    fmi2Integer *orders = in_array(in, n, sizeof *orders);
    fmi2Real *values = in_array(in, n, sizeof *values), *values2 = in_array(in, m, sizeof *values2);
    switch (in_u8(in) % 3) {
    case 0: CALL(s->c, fmi2GetDirectionalDerivative, s->c, vrs, n, vrs2, m, values, values2); break;
    case 1: CALL(s->c, fmi2SetRealInputDerivatives, s->c, vrs, n, orders, values); break;
    default: CALL(s->c, fmi2GetRealOutputDerivatives, s->c, vrs, n, orders, values); break;
    }
    free(vrs);
    free(vrs2);
    free(orders);
    free(values);
    free(values2);
}

/* The array length of a Model Exchange call: often the FMU's own number of continuous states or
 * event indicators (so that the call gets past the size check), else any. */
static size_t me_count(Input *in) {
    const size_t n = in_count(in, MAX_ARRAY);
#if MODEL_EXCHANGE
    if (n % 3 == 0) return N_STATES;
    if (n % 3 == 1) return N_EVENT_INDICATORS;
#endif
    return n;
}

static void op_model_exchange(Input *in) {
    Slot *s = slot(in);
    const size_t n = me_count(in);
    fmi2Real *x = in_array(in, n, sizeof *x);
    fmi2EventInfo info;
    fmi2Boolean a, b;
    const int flag = in_bool(in), null = in_bool(in);
    switch (in_u8(in) % 10) {
    case 0: CALL(s->c, fmi2EnterEventMode, s->c); break;
    case 1: CALL(s->c, fmi2NewDiscreteStates, s->c, null ? NULL : &info); break;
    case 2: CALL(s->c, fmi2EnterContinuousTimeMode, s->c); break;
    case 3: CALL(s->c, fmi2CompletedIntegratorStep, s->c, flag, &a, null ? NULL : &b); break;
    case 4: CALL(s->c, fmi2SetTime, s->c, in_real(in, N_VARIABLES)); break;
    case 5: CALL(s->c, fmi2SetContinuousStates, s->c, x, n); break;
    case 6: CALL(s->c, fmi2GetDerivatives, s->c, x, n); break;
    case 7: CALL(s->c, fmi2GetEventIndicators, s->c, x, n); break;
    case 8: CALL(s->c, fmi2GetContinuousStates, s->c, x, n); break;
    default: CALL(s->c, fmi2GetNominalsOfContinuousStates, s->c, x, n); break;
    }
    free(x);
}

static void op_status(Input *in) {
    Slot *s = slot(in);
    const fmi2StatusKind kind = (fmi2StatusKind)(in_u8(in) % 5);
    const int null = in_u8(in) < 32;
    fmi2Status st;
    fmi2Real r;
    fmi2Integer i;
    fmi2Boolean b;
    fmi2String str;
    switch (in_u8(in) % 6) {
    case 0: CALL(s->c, fmi2GetStatus, s->c, kind, null ? NULL : &st); break;
    case 1: CALL(s->c, fmi2GetRealStatus, s->c, kind, null ? NULL : &r); break;
    case 2: CALL(s->c, fmi2GetIntegerStatus, s->c, kind, null ? NULL : &i); break;
    case 3: CALL(s->c, fmi2GetBooleanStatus, s->c, kind, null ? NULL : &b); break;
    case 4: CALL(s->c, fmi2GetStringStatus, s->c, kind, null ? NULL : &str); break;
    default: CALL(s->c, fmi2CancelStep, s->c); break;
    }
}

static void op_platform(Input *in) {
    (void)in;
    fuzz_require(!strcmp(fmi2GetTypesPlatform(), fmi2TypesPlatform), "fmi2GetTypesPlatform");
    fuzz_require(!strcmp(fmi2GetVersion(), fmi2Version), "fmi2GetVersion");
}

typedef void (*Operation)(Input *in);

static const Operation OPERATIONS[] = {
    op_instantiate, op_free_instance, op_debug_logging, op_setup_experiment, op_enter_initialization,
    op_exit_initialization, op_terminate, op_reset, op_start, op_do_step, op_do_step, op_get_real, op_get_integer,
    op_get_boolean_string, op_set_real, op_set_real, op_set_integer, op_set_boolean_string, op_get_state,
    op_set_state, op_free_state, op_state_size, op_serialize, op_deserialize, op_derivatives, op_model_exchange,
    op_status, op_platform,
};

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    Input in = {data, size};
    while (in.n > 0) OPERATIONS[in_u8(&in) % (sizeof OPERATIONS / sizeof OPERATIONS[0])](&in);
    for (size_t i = 0; i < N_SLOTS; i++) release(&slots[i]);
    free(serialized);
    serialized = NULL;
    serialized_size = state_size = 0;
    return 0;
}
