/* Shared FMI layer: one instance type, one state machine, one set of checked
 * accessors, used by both fmi2Functions.c and fmi3Functions.c.
 *
 * Every model stores its variables in the array `v`, indexed by slot: one slot per scalar
 * and per array element (an array's elements consecutive, row-major). The generated config.h
 * gives N_DOF, the VR_* first slots and the variable table. FMI 2 value references are the
 * slots; FMI 3 addresses an array by its first slot, and one slot at FLAT_VR_BASE + slot (the
 * flat view: psmc_cosim/export.py writes it into the modelDescription of the FMI 3 FMUs of an
 * SSP, for importers that call fmi3GetFloat64 with one value per value reference). Integer
 * variables are stored as exact doubles. */
#ifndef PSMC_INSTANCE_H
#define PSMC_INSTANCE_H

#include <stddef.h>
#include <stdint.h>

#include "config.h"

#define FLAT_VR_BASE 0x01000000u /* 2^24, above every slot: export.py's FLAT_VR_BASE */

typedef enum { STATUS_OK = 0, STATUS_WARNING = 1, STATUS_DISCARD = 2, STATUS_ERROR = 3, STATUS_FATAL = 4 } Status;

/* States of the state machine. Co-simulation (FMI 2: instantiated, initializationMode,
 * stepComplete, terminated, error; FMI 3: the same with Step Mode); Model Exchange (FMI 2 and
 * 3: instantiated, initialization, eventMode, continuousTimeMode, terminated, error). Bit
 * flags so that a function can name the set of states it is allowed in. */
typedef enum {
    ST_INSTANTIATED = 1 << 0,
    ST_INITIALIZATION = 1 << 1,
    ST_STEP = 1 << 2,
    ST_TERMINATED = 1 << 3,
    ST_ERROR = 1 << 4,
    ST_EVENT = 1 << 5,      /* Model Exchange: Event Mode */
    ST_CONTINUOUS = 1 << 6  /* Model Exchange: Continuous-Time Mode */
} State;

#ifndef MODEL_EXCHANGE
#define MODEL_EXCHANGE 0 /* config.h: 1 when the component declares interfaces = ["cs", "me"] */
#endif

typedef enum { VT_REAL, VT_INTEGER } VarType;
typedef enum { VC_INDEPENDENT, VC_PARAMETER, VC_INPUT, VC_OUTPUT, VC_LOCAL } VarCausality;
typedef enum { VV_CONSTANT, VV_FIXED, VV_TUNABLE, VV_DISCRETE, VV_CONTINUOUS } VarVariability;

typedef struct {
    const char *name;
    VarType type;
    VarCausality causality;
    VarVariability variability;
    double start;
    double min, max;        /* allowed range, min/max excluded when *_open is set */
    int min_open, max_open;
    unsigned length;        /* an array's first slot: its elements; a scalar: 1; other elements: 0 */
} VarInfo;

extern const VarInfo VARIABLES[N_VARIABLES];

struct Instance;
typedef void (*LogFunction)(struct Instance *inst, Status status, const char *category, const char *message);

/* A model that keeps more state than its variables (e.g. the Monitor's sample window)
 * declares `memory = N` in component.toml: N doubles at `mem` (on the heap, so that an
 * Instance stays small), zeroed at instantiation and saved with the FMU state. The model
 * must check what it reads from there before using it as a count or an index: a
 * deserialized state may carry any bytes. */
#if MODEL_MEMORY > 0
#define INSTANCE_MEMORY double *mem;
#else
#define INSTANCE_MEMORY
#endif

typedef struct Instance {
    char *name;
    double v[N_VARIABLES];
    INSTANCE_MEMORY
    double time;
    State state;
    int logging_on;
    int outputs_stale;    /* inputs, parameters or states changed since outputs were computed */
    int initialized;      /* model_initialize has run for the current parameters */
    int model_exchange;   /* instantiated as Model Exchange (else co-simulation) */
    int first_event;      /* ME: the Event Mode entered by exiting Initialization Mode */
    LogFunction log;      /* set by the FMI 2 or FMI 3 adaptor */
    const void *host;     /* the adaptor's callback data (callbacks struct, environment) */
    void *host_env;
} Instance;

#define V(name) (inst->v[VR_##name])  /* a scalar, or an array's first element */
#define VA(name) (&inst->v[VR_##name]) /* an array's elements (row-major: VA(J)[i * N_DOF + j]) */

/* Logging: errors are always reported, other messages only with debug logging on. */
#if defined(__MINGW32__)
#define PRINTF_FORMAT __attribute__((format(gnu_printf, 3, 4)))
#elif defined(__GNUC__)
#define PRINTF_FORMAT __attribute__((format(printf, 3, 4)))
#else
#define PRINTF_FORMAT
#endif
void inst_log(Instance *inst, Status status, const char *fmt, ...) PRINTF_FORMAT;

/* Lifecycle */
void inst_init(Instance *inst);                      /* start values, state Instantiated */
int inst_alloc(Instance *inst);                      /* the model memory block: 0 on success */
void inst_release(Instance *inst);                   /* frees what inst_alloc allocated */
Status inst_check_state(Instance *inst, const char *function, unsigned allowed);
const char *inst_state_name(State s);               /* for messages: "Step Mode", ... */
Status inst_fail(Instance *inst, Status status);     /* enter Error for status >= Error */

Status inst_ensure_initialized(Instance *inst);      /* validate and initialize once per parameter set */
Status inst_ensure_outputs(Instance *inst);          /* initialize if due, then the outputs */
Status inst_enter_initialization(Instance *inst, double start_time);
Status inst_exit_initialization(Instance *inst);
Status inst_do_step(Instance *inst, const char *function, double t, double h);
Status inst_terminate(Instance *inst);

/* Checked access: value references, types, causality/variability against the state,
 * finiteness and declared ranges. With `arrays` 0 (FMI 2) every vr is one slot and nvalues
 * must be nvr; with `arrays` 1 (FMI 3) every vr must be a variable's first slot, it stands
 * for its `length` slots, and nvalues must be the sum of the lengths. */
Status inst_set(Instance *inst, const char *function, VarType type, const unsigned *vr, size_t nvr,
                const double *real_values, const int32_t *int_values, size_t nvalues, int arrays);
Status inst_get(Instance *inst, const char *function, VarType type, const unsigned *vr, size_t nvr,
                double *real_values, int32_t *int_values, size_t nvalues, int arrays);
/* One value against variable `info`: finite and in its declared range (variables.c; also
 * what a deserialized FMU state must hold, fmu_state.c). */
Status inst_check_value(Instance *inst, const char *function, const VarInfo *info, double x);
/* FMU state: a snapshot of every variable and the time (the state machine's state is
 * not part of it). get reuses *state when it is not NULL; serialized snapshots carry the
 * instantiation token, so that only the same model accepts them. */
Status inst_get_fmu_state(Instance *inst, const char *function, void **state);
Status inst_set_fmu_state(Instance *inst, const char *function, const void *state);
Status inst_free_fmu_state(Instance *inst, const char *function, void **state);
Status inst_fmu_state_size(Instance *inst, const char *function, size_t *size);
Status inst_serialize_fmu_state(Instance *inst, const char *function, const void *state, unsigned char *bytes, size_t size);
Status inst_deserialize_fmu_state(Instance *inst, const char *function, const unsigned char *bytes, size_t size,
                                  void **state);

/* Called for the variable types a model does not have (Boolean, String, ...): n = 0 is fine. */
Status inst_no_such_type(Instance *inst, const char *function, const char *type_name, const unsigned *vr, size_t nvr);
Status inst_unsupported(Instance *inst, const char *function);

#endif
