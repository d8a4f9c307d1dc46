/* libFuzzer target: the input bytes drive a sequence of FMI 3.0 calls into one FMU,
 * linked statically from the FMU's own sources/ folder (see run.sh).
 *
 * The same scheme as fuzz_fmi2.c: opcode bytes with operands (fuzz_common.h), two instance
 * slots with up to three FMU states each, every function of fmi3Functions.h (including
 * model exchange, scheduled execution, clocks and the variable types no model declares),
 * any order, any value reference, awkward values, steps and communication points, NULL
 * arrays and NULL output arguments, corrupted serialized states.
 *
 * nValueReferences and nValues are drawn independently, each array exactly as long as its
 * own count (fuzz_common.h); bool arguments are true or false (fmi3Boolean is bool). The
 * harness never passes a freed instance or state again and frees the states before their
 * instance. Invariants checked: statuses are fmi3Status values, a NULL instance gives
 * fmi3Error, valid instantiations succeed, invalid ones and every model-exchange or
 * scheduled-execution instantiation return NULL, log messages are bounded strings. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "fuzz_common.h"

#define N_SLOTS 2
#define N_SNAPSHOTS 3

typedef struct {
    fmi3Instance c;
    fmi3FMUState states[N_SNAPSHOTS];
    double state_time[N_SNAPSHOTS]; /* the time each state was taken at, as far as known */
    double t;                    /* the instance's time, as far as the harness knows */
} Slot;

static Slot slots[N_SLOTS];
static unsigned char *serialized; /* the last successfully serialized state */
static size_t serialized_size, state_size;
static double serialized_time;
static int environment; /* its address is the instanceEnvironment */

/* ------------------------------------------------------------ callbacks and checks */
static void log_message(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    fuzz_require(env == &environment, "the logger gets the instanceEnvironment");
    fuzz_require(category != NULL, "the logger gets a category");
    fuzz_require(status >= fmi3OK && status <= fmi3Fatal, "the logged status is an fmi3Status");
    fuzz_check_message(message, 0);
    fuzz_trace("  log [%s] %d: %s", category, (int)status, message);
}

static void intermediate_update(fmi3InstanceEnvironment env, fmi3Float64 time, fmi3Boolean set_requested,
                                fmi3Boolean get_allowed, fmi3Boolean step_finished, fmi3Boolean can_return_early,
                                fmi3Boolean *early_return_requested, fmi3Float64 *early_return_time) {
    (void)env; (void)time; (void)set_requested; (void)get_allowed; (void)step_finished; (void)can_return_early;
    (void)early_return_requested; (void)early_return_time;
    fuzz_require(0, "no FMU asks for intermediate updates (providesIntermediateUpdate=false)");
}

static void clock_update(fmi3InstanceEnvironment env) {
    (void)env;
    fuzz_require(0, "no FMU has clocks");
}

static fmi3Status check(fmi3Instance c, fmi3Status s, const char *function) {
    fuzz_allow_allocations();
    fuzz_trace("%s -> %d", function, (int)s);
    fuzz_require(s >= fmi3OK && s <= fmi3Fatal, "the status is an fmi3Status");
    fuzz_require(c != NULL || s == fmi3Error, "a NULL instance gives fmi3Error");
    return s;
}

#define CALL(c, function, ...) check((c), function(__VA_ARGS__), #function)

static Slot *slot(Input *in) { return &slots[in_u8(in) % N_SLOTS]; }

static size_t state_index(Input *in) { return in_u8(in) % N_SNAPSHOTS; }

/* Free the slot's states, then its instance. */
static void release(Slot *s) {
    for (size_t k = 0; k < N_SNAPSHOTS; k++) {
        if (!s->states[k]) continue;
        fuzz_require(CALL(s->c, fmi3FreeFMUState, s->c, &s->states[k]) == fmi3OK, "a state can always be freed");
        fuzz_require(s->states[k] == NULL, "fmi3FreeFMUState clears the pointer");
    }
    fmi3FreeInstance(s->c);
    memset(s, 0, sizeof *s);
}

/* ------------------------------------------------------------ life cycle */
static const char *token(Input *in, char *buf, size_t cap) {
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

typedef struct {
    char name_buf[48], token_buf[64], res_buf[32];
    const char *name, *token, *resources;
    fmi3Boolean visible, logging;
    fmi3LogMessageCallback log;
} Common;

static void common_arguments(Input *in, Common *a) {
    a->name = in_string(in, a->name_buf, sizeof a->name_buf, 1);
    a->token = token(in, a->token_buf, sizeof a->token_buf);
    a->resources = in_string(in, a->res_buf, sizeof a->res_buf, 1);
    a->visible = in_bool(in);
    a->logging = in_bool(in);
    a->log = in_u8(in) < 240 ? log_message : NULL;
}

static void op_instantiate(Input *in) {
    Slot *s = slot(in);
    Common a;
    fmi3Boolean event_mode, early_return;
    size_t n_required;
    unsigned *required;
    int valid;
    uint8_t fail;
    common_arguments(in, &a);
    event_mode = in_u8(in) >= 224;
    early_return = in_bool(in);
    n_required = in_u8(in) >= 224 ? in_count(in, MAX_ARRAY) : 0;
    required = in_vrs(in, n_required);
    valid = a.name && *a.name && a.token && !strcmp(a.token, INSTANTIATION_TOKEN) && !event_mode && n_required == 0;
    fail = in_u8(in);
    release(s);
    fuzz_fail_allocation(fail >= 224 ? fail % 4 : -1);
    s->c = fmi3InstantiateCoSimulation(a.name, a.token, a.resources, a.visible, a.logging, event_mode, early_return,
                                       required, n_required, &environment, a.log,
                                       in_bool(in) ? intermediate_update : NULL);
    fuzz_allow_allocations();
    free(required);
    fuzz_trace("fmi3InstantiateCoSimulation -> %p", s->c);
    fuzz_require(valid || s->c == NULL, "an invalid fmi3InstantiateCoSimulation returns NULL");
    fuzz_require(!valid || fail >= 224 || s->c != NULL, "a valid fmi3InstantiateCoSimulation returns an instance");
}

static void op_instantiate_other(Input *in) {
    Common a;
    fmi3Instance c;
    common_arguments(in, &a);
    if (in_bool(in)) {
#if MODEL_EXCHANGE
        /* both interfaces: a Model Exchange instance goes into a slot, the calls then drive it */
        Slot *s = slot(in);
        const int valid = a.name && *a.name && a.token && !strcmp(a.token, INSTANTIATION_TOKEN);
        release(s);
        s->c = fmi3InstantiateModelExchange(a.name, a.token, a.resources, a.visible, a.logging, &environment, a.log);
        s->t = 0.0;
        fuzz_require(valid || s->c == NULL, "an invalid fmi3InstantiateModelExchange returns NULL");
        fuzz_require(!valid || s->c != NULL, "a valid fmi3InstantiateModelExchange returns an instance");
        return;
#else
        c = fmi3InstantiateModelExchange(a.name, a.token, a.resources, a.visible, a.logging, &environment, a.log);
#endif
    } else
        c = fmi3InstantiateScheduledExecution(a.name, a.token, a.resources, a.visible, a.logging, &environment, a.log,
                                              clock_update, NULL, NULL);
    fuzz_require(c == NULL, "model exchange and scheduled execution are refused");
}

static void op_free_instance(Input *in) {
    Slot *s = slot(in);
    if (in_u8(in) < 16) fmi3FreeInstance(NULL);
    release(s);
}

static void op_debug_logging(Input *in) {
    Slot *s = slot(in);
    char bufs[3][16];
    const fmi3Boolean on = in_bool(in);
    const size_t n = in_count(in, 3);
    fmi3String *categories = in_array(in, n, sizeof *categories);
    for (size_t i = 0; categories && i < n; i++) categories[i] = in_string(in, bufs[i], sizeof bufs[i], 0);
    CALL(s->c, fmi3SetDebugLogging, s->c, on, n, categories);
    free(categories);
}

static void op_enter_initialization(Input *in) {
    Slot *s = slot(in);
    const fmi3Boolean tol_defined = in_bool(in), stop_defined = in_bool(in);
    const double tolerance = in_real(in, N_VARIABLES), start = in_time(in, 0.0);
    const double stop = start + in_real(in, N_VARIABLES);
    if (CALL(s->c, fmi3EnterInitializationMode, s->c, tol_defined, tolerance, start, stop_defined, stop) == fmi3OK)
        s->t = start;
}

static void op_mode(Input *in) {
    Slot *s = slot(in);
    switch (in_u8(in) % 4) {
    case 0: CALL(s->c, fmi3ExitInitializationMode, s->c); break;
    case 1: CALL(s->c, fmi3Terminate, s->c); break;
    case 2: CALL(s->c, fmi3EnterEventMode, s->c); break;
    default: CALL(s->c, fmi3EnterStepMode, s->c); break;
    }
}

/* Initialization and Step Mode in one operation: deeper sequences come sooner. */
static void op_start(Input *in) {
    Slot *s = slot(in);
    const double start = in_bool(in) ? 0.0 : in_time(in, 0.0);
    if (CALL(s->c, fmi3EnterInitializationMode, s->c, false, 0.0, start, false, 0.0) == fmi3OK) {
        s->t = start;
        CALL(s->c, fmi3ExitInitializationMode, s->c);
    }
}

static void op_reset(Input *in) {
    Slot *s = slot(in);
    if (CALL(s->c, fmi3Reset, s->c) == fmi3OK) s->t = 0.0;
}

static void op_do_step(Input *in) {
    Slot *s = slot(in);
    double now = s->t, point, h, last = -1.0;
    fmi3Boolean event = true, terminate = true, early = true;
    const uint8_t nulls = in_u8(in) >= 224 ? in_u8(in) : 0; /* bit i: output argument i is NULL */
    if (in_u8(in) >= 192) { /* ask the FMU for its time first */
        const fmi3ValueReference vr = VR_time;
        if (CALL(s->c, fmi3GetFloat64, s->c, &vr, 1, &now, 1) != fmi3OK) now = s->t;
    }
    point = in_time(in, now);
    h = in_step(in);
    if (CALL(s->c, fmi3DoStep, s->c, point, h, in_bool(in), nulls & 1 ? NULL : &event, nulls & 2 ? NULL : &terminate,
             nulls & 4 ? NULL : &early, nulls & 8 ? NULL : &last) != fmi3OK)
        return;
    fuzz_require(!event && !terminate && !early, "no events, termination requests or early returns");
    fuzz_require(last == point + h, "lastSuccessfulTime is the end of the step");
    s->t = last;
}

/* ------------------------------------------------------------ variables */
/* Value references and values for a Float64/Int32 call: nvr and nValues drawn apart. */
typedef struct {
    size_t nvr, nvalues;
    unsigned *vrs;
    void *values;
} Args;

static void arguments(Input *in, Args *a, size_t elem_size, int one_count) {
    a->nvr = in_count(in, MAX_ARRAY);
    a->nvalues = in_u8(in) < 224 || one_count ? a->nvr : in_count(in, MAX_ARRAY);
    a->vrs = in_vrs(in, a->nvr);
    a->values = in_array(in, a->nvalues, elem_size);
}

static void release_arguments(Args *a) {
    free(a->vrs);
    free(a->values);
}

static unsigned vr_at(const Args *a, size_t i) { return a->vrs && i < a->nvr ? a->vrs[i] : N_VARIABLES; }

static void op_float64(Input *in) {
    Slot *s = slot(in);
    const int set = in_bool(in);
    Args a;
    arguments(in, &a, sizeof(fmi3Float64), 0);
    if (set) {
        for (size_t i = 0; a.values && i < a.nvalues; i++) ((fmi3Float64 *)a.values)[i] = in_real(in, vr_at(&a, i));
        CALL(s->c, fmi3SetFloat64, s->c, a.vrs, a.nvr, a.values, a.nvalues);
    } else {
        CALL(s->c, fmi3GetFloat64, s->c, a.vrs, a.nvr, a.values, a.nvalues);
    }
    release_arguments(&a);
}

static void op_int32(Input *in) {
    Slot *s = slot(in);
    const int set = in_bool(in);
    Args a;
    arguments(in, &a, sizeof(fmi3Int32), 0);
    if (set) {
        for (size_t i = 0; a.values && i < a.nvalues; i++) ((fmi3Int32 *)a.values)[i] = in_int(in, vr_at(&a, i));
        CALL(s->c, fmi3SetInt32, s->c, a.vrs, a.nvr, a.values, a.nvalues);
    } else {
        CALL(s->c, fmi3GetInt32, s->c, a.vrs, a.nvr, a.values, a.nvalues);
    }
    release_arguments(&a);
}

/* The types no model declares, getters and setters: values are zeroed (false Booleans and
 * Clocks, empty binaries) or empty strings. Clock arrays have no count of their own: nvr. */
enum { TYPE_STRING = 9, TYPE_CLOCK = 11 };

static void get_other(Slot *s, uint8_t type, Args *a, size_t *sizes) {
    switch (type % 12) {
    case 0: CALL(s->c, fmi3GetFloat32, s->c, a->vrs, a->nvr, a->values, a->nvalues); break;
    case 1: CALL(s->c, fmi3GetInt8, s->c, a->vrs, a->nvr, a->values, a->nvalues); break;
    case 2: CALL(s->c, fmi3GetUInt8, s->c, a->vrs, a->nvr, a->values, a->nvalues); break;
    case 3: CALL(s->c, fmi3GetInt16, s->c, a->vrs, a->nvr, a->values, a->nvalues); break;
    case 4: CALL(s->c, fmi3GetUInt16, s->c, a->vrs, a->nvr, a->values, a->nvalues); break;
    case 5: CALL(s->c, fmi3GetUInt32, s->c, a->vrs, a->nvr, a->values, a->nvalues); break;
    case 6: CALL(s->c, fmi3GetInt64, s->c, a->vrs, a->nvr, a->values, a->nvalues); break;
    case 7: CALL(s->c, fmi3GetUInt64, s->c, a->vrs, a->nvr, a->values, a->nvalues); break;
    case 8: CALL(s->c, fmi3GetBoolean, s->c, a->vrs, a->nvr, a->values, a->nvalues); break;
    case 9: CALL(s->c, fmi3GetString, s->c, a->vrs, a->nvr, a->values, a->nvalues); break;
    case 10: CALL(s->c, fmi3GetBinary, s->c, a->vrs, a->nvr, sizes, a->values, a->nvalues); break;
    default: CALL(s->c, fmi3GetClock, s->c, a->vrs, a->nvr, a->values); break;
    }
}

static void set_other(Slot *s, uint8_t type, Args *a, size_t *sizes) {
    switch (type % 12) {
    case 0: CALL(s->c, fmi3SetFloat32, s->c, a->vrs, a->nvr, a->values, a->nvalues); break;
    case 1: CALL(s->c, fmi3SetInt8, s->c, a->vrs, a->nvr, a->values, a->nvalues); break;
    case 2: CALL(s->c, fmi3SetUInt8, s->c, a->vrs, a->nvr, a->values, a->nvalues); break;
    case 3: CALL(s->c, fmi3SetInt16, s->c, a->vrs, a->nvr, a->values, a->nvalues); break;
    case 4: CALL(s->c, fmi3SetUInt16, s->c, a->vrs, a->nvr, a->values, a->nvalues); break;
    case 5: CALL(s->c, fmi3SetUInt32, s->c, a->vrs, a->nvr, a->values, a->nvalues); break;
    case 6: CALL(s->c, fmi3SetInt64, s->c, a->vrs, a->nvr, a->values, a->nvalues); break;
    case 7: CALL(s->c, fmi3SetUInt64, s->c, a->vrs, a->nvr, a->values, a->nvalues); break;
    case 8: CALL(s->c, fmi3SetBoolean, s->c, a->vrs, a->nvr, a->values, a->nvalues); break;
    case 9: CALL(s->c, fmi3SetString, s->c, a->vrs, a->nvr, a->values, a->nvalues); break;
    case 10: CALL(s->c, fmi3SetBinary, s->c, a->vrs, a->nvr, sizes, a->values, a->nvalues); break;
    default: CALL(s->c, fmi3SetClock, s->c, a->vrs, a->nvr, a->values); break;
    }
}

static void op_other_types(Input *in) {
    Slot *s = slot(in);
    const int set = in_bool(in);
    const uint8_t type = in_u8(in);
    Args a;
    size_t *sizes;
    arguments(in, &a, sizeof(fmi3UInt64), type % 12 == TYPE_CLOCK); /* the widest element: pointer, 64 bits */
    sizes = in_array(in, a.nvalues, sizeof *sizes);
    for (size_t i = 0; type % 12 == TYPE_STRING && a.values && i < a.nvalues; i++) ((fmi3String *)a.values)[i] = "";
    if (set)
        set_other(s, type, &a, sizes);
    else
        get_other(s, type, &a, sizes);
    release_arguments(&a);
    free(sizes);
}

/* ------------------------------------------------------------ FMU state */
static void op_get_state(Input *in) {
    Slot *s = slot(in);
    const size_t k = state_index(in);
    fmi3FMUState *where = in_u8(in) < 8 ? NULL : &s->states[k];
    fuzz_maybe_fail_allocation(in);
    if (CALL(s->c, fmi3GetFMUState, s->c, where) != fmi3OK) return;
    fuzz_require(s->states[k] != NULL, "fmi3GetFMUState gives a state");
    s->state_time[k] = s->t;
}

static void op_set_state(Input *in) {
    Slot *s = slot(in);
    const size_t k = state_index(in);
    if (CALL(s->c, fmi3SetFMUState, s->c, s->states[k]) == fmi3OK) s->t = s->state_time[k];
}

static void op_free_state(Input *in) {
    Slot *s = slot(in);
    const size_t k = state_index(in);
    fmi3FMUState *where = in_u8(in) < 8 ? NULL : &s->states[k];
    if (CALL(s->c, fmi3FreeFMUState, s->c, where) == fmi3OK && where)
        fuzz_require(s->states[k] == NULL, "fmi3FreeFMUState clears the pointer");
}

static void op_state_size(Input *in) {
    Slot *s = slot(in);
    const size_t k = state_index(in);
    size_t size = 0;
    if (CALL(s->c, fmi3SerializedFMUStateSize, s->c, s->states[k], in_u8(in) < 8 ? NULL : &size) != fmi3OK) return;
    fuzz_require(size > 0 && size < 1 << 20, "a plausible serialized size");
    state_size = size;
}

static void op_serialize(Input *in) {
    Slot *s = slot(in);
    const size_t k = state_index(in);
    size_t size = state_size;
    unsigned char *bytes;
    if (in_u8(in) < 128) CALL(s->c, fmi3SerializedFMUStateSize, s->c, s->states[k], &size); /* ask first */
    size = in_size_near(in, size);
    bytes = in_array(in, size, 1);
    if (CALL(s->c, fmi3SerializeFMUState, s->c, s->states[k], bytes, size) == fmi3OK && bytes) {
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
    fmi3FMUState *where = in_u8(in) < 8 ? NULL : &s->states[k];
    const int and_set = in_bool(in); /* then set the instance to it */
    fuzz_maybe_fail_allocation(in);
    if (CALL(s->c, fmi3DeserializeFMUState, s->c, bytes, size, where) == fmi3OK) {
        fuzz_require(s->states[k] != NULL, "fmi3DeserializeFMUState gives a state");
        s->state_time[k] = serialized_time;
        if (and_set && CALL(s->c, fmi3SetFMUState, s->c, s->states[k]) == fmi3OK) s->t = serialized_time;
    }
    free(bytes);
}

/* ------------------------------------------------------------ what the FMUs reject */
static void op_derivatives(Input *in) {
    Slot *s = slot(in);
    const size_t nu = in_count(in, MAX_ARRAY), nk = in_count(in, MAX_ARRAY);
    const size_t ns = in_count(in, MAX_ARRAY), nsens = in_count(in, MAX_ARRAY);
    unsigned *u = in_vrs(in, nu), *k = in_vrs(in, nk);
    fmi3Float64 *seed = in_array(in, ns, sizeof *seed), *sens = in_array(in, nsens, sizeof *sens);
    fmi3Int32 *orders = in_array(in, nu, sizeof *orders);
    switch (in_u8(in) % 3) {
    case 0: CALL(s->c, fmi3GetDirectionalDerivative, s->c, u, nu, k, nk, seed, ns, sens, nsens); break;
    case 1: CALL(s->c, fmi3GetAdjointDerivative, s->c, u, nu, k, nk, seed, ns, sens, nsens); break;
    default: CALL(s->c, fmi3GetOutputDerivatives, s->c, u, nu, orders, sens, nsens); break;
    }
    free(u);
    free(k);
    free(seed);
    free(sens);
    free(orders);
}

static void op_dependencies(Input *in) {
    Slot *s = slot(in);
    const unsigned vr = in_vr(in);
    const size_t n = in_count(in, MAX_ARRAY);
    size_t count, *elements = in_array(in, n, sizeof *elements), *elements2 = in_array(in, n, sizeof *elements2);
    unsigned *independents = in_array(in, n, sizeof *independents);
    fmi3DependencyKind *kinds = in_array(in, n, sizeof *kinds);
    if (in_bool(in))
        CALL(s->c, fmi3GetNumberOfVariableDependencies, s->c, vr, in_bool(in) ? &count : NULL);
    else
        CALL(s->c, fmi3GetVariableDependencies, s->c, vr, elements, independents, elements2, kinds, n);
    free(elements);
    free(elements2);
    free(independents);
    free(kinds);
}

static void op_clocks(Input *in) {
    Slot *s = slot(in);
    const size_t n = in_count(in, MAX_ARRAY);
    unsigned *vrs = in_vrs(in, n);
    fmi3Float64 *x = in_array(in, n, sizeof *x);
    fmi3UInt64 *counters = in_array(in, n, sizeof *counters), *resolutions = in_array(in, n, sizeof *resolutions);
    fmi3IntervalQualifier *qualifiers = in_array(in, n, sizeof *qualifiers);
    switch (in_u8(in) % 9) {
    case 0: CALL(s->c, fmi3GetIntervalDecimal, s->c, vrs, n, x, qualifiers); break;
    case 1: CALL(s->c, fmi3GetIntervalFraction, s->c, vrs, n, counters, resolutions, qualifiers); break;
    case 2: CALL(s->c, fmi3GetShiftDecimal, s->c, vrs, n, x); break;
    case 3: CALL(s->c, fmi3GetShiftFraction, s->c, vrs, n, counters, resolutions); break;
    case 4: CALL(s->c, fmi3SetIntervalDecimal, s->c, vrs, n, x); break;
    case 5: CALL(s->c, fmi3SetIntervalFraction, s->c, vrs, n, counters, resolutions); break;
    case 6: CALL(s->c, fmi3SetShiftDecimal, s->c, vrs, n, x); break;
    case 7: CALL(s->c, fmi3SetShiftFraction, s->c, vrs, n, counters, resolutions); break;
    default: {
        const unsigned clock = in_vr(in);
        CALL(s->c, fmi3ActivateModelPartition, s->c, clock, in_real(in, N_VARIABLES));
        break;
    }
    }
    free(vrs);
    free(x);
    free(counters);
    free(resolutions);
    free(qualifiers);
}

static void op_configuration(Input *in) {
    Slot *s = slot(in);
    fmi3Boolean flags[5];
    fmi3Float64 next;
    const int null = in_bool(in);
    switch (in_u8(in) % 4) {
    case 0: CALL(s->c, fmi3EnterConfigurationMode, s->c); break;
    case 1: CALL(s->c, fmi3ExitConfigurationMode, s->c); break;
    case 2: CALL(s->c, fmi3EvaluateDiscreteStates, s->c); break;
    default:
        CALL(s->c, fmi3UpdateDiscreteStates, s->c, &flags[0], &flags[1], &flags[2], &flags[3], null ? NULL : &flags[4],
             &next);
        break;
    }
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
    fmi3Float64 *x = in_array(in, n, sizeof *x);
    fmi3Boolean a, b;
    size_t count;
    const int flag = in_bool(in), null = in_bool(in);
    switch (in_u8(in) % 10) {
    case 0: CALL(s->c, fmi3EnterContinuousTimeMode, s->c); break;
    case 1: CALL(s->c, fmi3CompletedIntegratorStep, s->c, flag, &a, null ? NULL : &b); break;
    case 2: CALL(s->c, fmi3SetTime, s->c, in_real(in, N_VARIABLES)); break;
    case 3: CALL(s->c, fmi3SetContinuousStates, s->c, x, n); break;
    case 4: CALL(s->c, fmi3GetContinuousStateDerivatives, s->c, x, n); break;
    case 5: CALL(s->c, fmi3GetEventIndicators, s->c, x, n); break;
    case 6: CALL(s->c, fmi3GetContinuousStates, s->c, x, n); break;
    case 7: CALL(s->c, fmi3GetNominalsOfContinuousStates, s->c, x, n); break;
    case 8: CALL(s->c, fmi3GetNumberOfEventIndicators, s->c, null ? NULL : &count); break;
    default: CALL(s->c, fmi3GetNumberOfContinuousStates, s->c, null ? NULL : &count); break;
    }
    free(x);
}

static void op_version(Input *in) {
    (void)in;
    fuzz_require(!strcmp(fmi3GetVersion(), fmi3Version), "fmi3GetVersion");
}

typedef void (*Operation)(Input *in);

static const Operation OPERATIONS[] = {
    op_instantiate, op_instantiate_other, op_free_instance, op_debug_logging, op_enter_initialization, op_mode,
    op_mode, op_reset, op_start, op_do_step, op_do_step, op_float64, op_float64, op_int32, op_other_types, op_get_state,
    op_set_state, op_free_state, op_state_size, op_serialize, op_deserialize, op_derivatives, op_dependencies,
    op_clocks, op_configuration, op_model_exchange, op_version,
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
