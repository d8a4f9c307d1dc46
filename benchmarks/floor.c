/* floor.c: the cheapest master for the sine scenario, as a lower bound for
 * benchmarks/bench_cosim.py.
 *
 * It loads the Reference, PSMC and Plant FMUs (already extracted) with dlopen/dlsym,
 * instantiates them as psmc_cosim.master does (instances "reference", "controller",
 * "plant", default parameters, start time 0) and runs the master's Gauss-Seidel loop
 * with the same FMI calls per communication step, in the same order and with the same
 * buffer sizes:
 *
 *   get plant outputs (5); get reference outputs (4);
 *   set controller inputs (6), get controller outputs (10);
 *   set plant input u (1), get plant outputs (5);
 *   doStep reference, controller, plant (t_k -> t_k + h).
 *
 * The exchange runs at t_0 .. t_N and the doSteps at t_0 .. t_{N-1}, as in the master.
 * It prints the wall time of the loop per communication step (CLOCK_MONOTONIC,
 * instantiation excluded) and the plant's q read at t_N.
 *
 *   usage: floor 2|3 DIR [STEPS]   (DIR/Reference, DIR/PSMC, DIR/Plant: extracted FMUs)
 *   build: cc -O2 -Wall -Wextra -Werror -I<fmpy>/c-code floor.c -o floor -ldl
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

#define H 1e-5
#define DEFAULT_STEPS 100000L

enum { REF, CTRL, PLANT, N_FMUS };
static const char *const MODEL[N_FMUS] = {"Reference", "PSMC", "Plant"};
static const char *const INSTANCE[N_FMUS] = {"reference", "controller", "plant"};

/* Value references, from the FMUs' modelDescription.xml; inputs in the order of the
 * System's connections, as the master sets them. */
static const fmi3ValueReference OUT_VR[N_FMUS][10] = {
    {8, 9, 10, 11},                         /* reference: q_d qd_d qdd_d qddd_d */
    {20, 21, 22, 23, 24, 25, 26, 27, 28, 29}, /* controller: u p pd f_smc s e1 e2 e3 fhat1 dfhat1_dx2 */
    {11, 12, 13, 14, 15},                   /* plant: q qd qdd m c */
};
static const size_t N_OUT[N_FMUS] = {4, 10, 5};
static const fmi3ValueReference IN_VR[N_FMUS][6] = {
    {0},
    {16, 17, 18, 19, 14, 15}, /* controller: q_d qd_d qdd_d qddd_d q qd */
    {10},                     /* plant: u */
};
static const size_t N_IN[N_FMUS] = {0, 6, 1};

typedef struct {
    void *so;
    void *c; /* fmi2Component or fmi3Instance */
    double out[10], in[6];
    fmi2GetRealTYPE *get2;
    fmi2SetRealTYPE *set2;
    fmi2DoStepTYPE *step2;
    fmi2FreeInstanceTYPE *free2;
    fmi3GetFloat64TYPE *get3;
    fmi3SetFloat64TYPE *set3;
    fmi3DoStepTYPE *step3;
    fmi3FreeInstanceTYPE *free3;
} Fmu;

static Fmu fmus[N_FMUS];

static void die(const char *fmt, ...) {
    va_list ap;
    fputs("floor: ", stderr);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
    exit(1);
}

/* FMI 2 logger: the message is a printf format for the variadic arguments. */
static void logger2(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                    fmi2String category, fmi2String message, ...) {
    va_list ap;
    (void)env;
    fprintf(stderr, "[%s] %s (status %d): ", instance ? instance : "?", category ? category : "", (int)status);
    va_start(ap, message);
    vfprintf(stderr, message, ap);
    va_end(ap);
    fputc('\n', stderr);
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    fprintf(stderr, "[%s] %s (status %d): %s\n", (const char *)env, category ? category : "", (int)status,
            message ? message : "");
}

static const fmi2CallbackFunctions CALLBACKS2 = {logger2, calloc, free, NULL, NULL};

static void *sym(int i, const char *name) {
    void *f = dlsym(fmus[i].so, name);
    if (!f) die("%s: no symbol %s", MODEL[i], name);
    return f;
}

/* The value of attribute `attr` in DIR/MODEL/modelDescription.xml (guid or instantiationToken). */
static char *read_token(const char *dir, int i, const char *attr) {
    char path[4096], key[64], *xml, *start, *end;
    long size;
    FILE *f;
    snprintf(path, sizeof path, "%s/%s/modelDescription.xml", dir, MODEL[i]);
    if (!(f = fopen(path, "rb"))) die("cannot open %s", path);
    if (fseek(f, 0, SEEK_END) || (size = ftell(f)) < 0 || fseek(f, 0, SEEK_SET)) die("cannot read %s", path);
    if (!(xml = calloc((size_t)size + 1, 1))) die("out of memory");
    if (fread(xml, 1, (size_t)size, f) != (size_t)size) die("cannot read %s", path);
    fclose(f);
    snprintf(key, sizeof key, " %s=\"", attr);
    if (!(start = strstr(xml, key)) || !(end = strchr(start += strlen(key), '"'))) die("no %s in %s", attr, path);
    *end = '\0';
    memmove(xml, start, (size_t)(end - start) + 1);
    return xml;
}

/* dlopen DIR/MODEL and instantiate it (FMI 2: and fmi2SetupExperiment at t = 0). */
static void open_fmu(int v, const char *dir, int i) {
    char path[4096];
    char *token = read_token(dir, i, v == 2 ? "guid" : "instantiationToken");
    Fmu *m = &fmus[i];
    snprintf(path, sizeof path, "%s/%s/binaries/%s/%s.so", dir, MODEL[i], v == 2 ? "linux64" : "x86_64-linux",
             MODEL[i]);
    if (!(m->so = dlopen(path, RTLD_NOW | RTLD_LOCAL))) die("dlopen: %s", dlerror());
    if (v == 2) {
        fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)sym(i, "fmi2Instantiate");
        fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)sym(i, "fmi2SetupExperiment");
        fmi2Status s;
        m->get2 = (fmi2GetRealTYPE *)sym(i, "fmi2GetReal");
        m->set2 = (fmi2SetRealTYPE *)sym(i, "fmi2SetReal");
        m->step2 = (fmi2DoStepTYPE *)sym(i, "fmi2DoStep");
        m->free2 = (fmi2FreeInstanceTYPE *)sym(i, "fmi2FreeInstance");
        snprintf(path, sizeof path, "file://%s/%s/resources", dir, MODEL[i]);
        m->c = instantiate(INSTANCE[i], fmi2CoSimulation, token, path, &CALLBACKS2, fmi2False, fmi2False);
        if (!m->c) die("%s: fmi2Instantiate failed", INSTANCE[i]);
        if ((s = setup(m->c, fmi2False, 0.0, 0.0, fmi2False, 0.0)) != fmi2OK)
            die("%s: fmi2SetupExperiment returned status %d", INSTANCE[i], (int)s);
    } else {
        fmi3InstantiateCoSimulationTYPE *instantiate =
            (fmi3InstantiateCoSimulationTYPE *)sym(i, "fmi3InstantiateCoSimulation");
        m->get3 = (fmi3GetFloat64TYPE *)sym(i, "fmi3GetFloat64");
        m->set3 = (fmi3SetFloat64TYPE *)sym(i, "fmi3SetFloat64");
        m->step3 = (fmi3DoStepTYPE *)sym(i, "fmi3DoStep");
        m->free3 = (fmi3FreeInstanceTYPE *)sym(i, "fmi3FreeInstance");
        snprintf(path, sizeof path, "%s/%s/resources/", dir, MODEL[i]);
        m->c = instantiate(INSTANCE[i], token, path, fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0,
                           (fmi3InstanceEnvironment)INSTANCE[i], logger3, NULL);
        if (!m->c) die("%s: fmi3InstantiateCoSimulation failed", INSTANCE[i]);
    }
    free(token);
}

/* Enter (start time 0), then exit, Initialization Mode: called for all instances in turn. */
static void enter_initialization(int v, int i) {
    int s = v == 2 ? (int)((fmi2EnterInitializationModeTYPE *)sym(i, "fmi2EnterInitializationMode"))(fmus[i].c)
                   : (int)((fmi3EnterInitializationModeTYPE *)sym(i, "fmi3EnterInitializationMode"))(
                         fmus[i].c, fmi3False, 0.0, 0.0, fmi3False, 0.0);
    if (s != 0) die("%s: fmi%dEnterInitializationMode returned status %d", INSTANCE[i], v, s);
}

static void exit_initialization(int v, int i) {
    int s = v == 2 ? (int)((fmi2ExitInitializationModeTYPE *)sym(i, "fmi2ExitInitializationMode"))(fmus[i].c)
                   : (int)((fmi3ExitInitializationModeTYPE *)sym(i, "fmi3ExitInitializationMode"))(fmus[i].c);
    if (s != 0) die("%s: fmi%dExitInitializationMode returned status %d", INSTANCE[i], v, s);
}

/* Any status but OK ends the run (the FMU has logged its message through the callback). */
static void check(int status, int v, const char *what, int i, double t) {
    if (status != 0) die("%s: fmi%d%s returned status %d at t = %.17g", INSTANCE[i], v, what, status, t);
}

static void get_outputs(int v, int i, double t) {
    Fmu *m = &fmus[i];
    check(v == 2 ? (int)m->get2(m->c, OUT_VR[i], N_OUT[i], m->out) : (int)m->get3(m->c, OUT_VR[i], N_OUT[i], m->out, N_OUT[i]),
          v, v == 2 ? "GetReal" : "GetFloat64", i, t);
}

static void set_inputs(int v, int i, double t) {
    Fmu *m = &fmus[i];
    check(v == 2 ? (int)m->set2(m->c, IN_VR[i], N_IN[i], m->in) : (int)m->set3(m->c, IN_VR[i], N_IN[i], m->in, N_IN[i]),
          v, v == 2 ? "SetReal" : "SetFloat64", i, t);
}

static void do_step(int v, int i, double t) {
    Fmu *m = &fmus[i];
    if (v == 2) {
        check((int)m->step2(m->c, t, H, fmi2True), v, "DoStep", i, t);
    } else {
        fmi3Boolean event = fmi3False, terminate = fmi3False, early = fmi3False;
        fmi3Float64 last = 0.0;
        check((int)m->step3(m->c, t, H, fmi3True, &event, &terminate, &early, &last), v, "DoStep", i, t);
        if (terminate || early) die("%s: fmi3DoStep asked to terminate or returned early at t = %.17g", INSTANCE[i], t);
    }
}

/* The timed loop; v is a constant at each call site so the compiler can specialise it. */
static void run(int v, long n) {
    Fmu *ref = &fmus[REF], *ctrl = &fmus[CTRL], *plant = &fmus[PLANT];
    for (long k = 0;; k++) {
        const double t = 0.0 + (double)k * H;
        get_outputs(v, PLANT, t);
        get_outputs(v, REF, t);
        for (int j = 0; j < 4; j++) ctrl->in[j] = ref->out[j];
        ctrl->in[4] = plant->out[0];
        ctrl->in[5] = plant->out[1];
        set_inputs(v, CTRL, t);
        get_outputs(v, CTRL, t);
        plant->in[0] = ctrl->out[0];
        set_inputs(v, PLANT, t);
        get_outputs(v, PLANT, t);
        if (k == n) break;
        for (int i = 0; i < N_FMUS; i++) do_step(v, i, t);
    }
}

int main(int argc, char **argv) {
    struct timespec t0, t1;
    long n = DEFAULT_STEPS;
    int v;
    char *end;
    if (argc < 3 || argc > 4 || (strcmp(argv[1], "2") && strcmp(argv[1], "3"))) {
        fprintf(stderr, "usage: %s 2|3 DIR [STEPS]\n", argv[0]);
        return 2;
    }
    v = argv[1][0] - '0';
    if (argc == 4 && ((n = strtol(argv[3], &end, 10)) < 1 || *end)) die("STEPS must be an integer >= 1, got %s", argv[3]);
    for (int i = 0; i < N_FMUS; i++) open_fmu(v, argv[2], i);
    for (int i = 0; i < N_FMUS; i++) enter_initialization(v, i);
    for (int i = 0; i < N_FMUS; i++) exit_initialization(v, i);

    clock_gettime(CLOCK_MONOTONIC, &t0);
    if (v == 2)
        run(2, n);
    else
        run(3, n);
    clock_gettime(CLOCK_MONOTONIC, &t1);

    printf("fmi %d\nsteps %ld\nus_per_step %.6f\nq %.17g\n", v, n,
           ((double)(t1.tv_sec - t0.tv_sec) * 1e6 + (double)(t1.tv_nsec - t0.tv_nsec) * 1e-3) / (double)n,
           fmus[PLANT].out[0]);
    for (int i = 0; i < N_FMUS; i++) {
        if (v == 2)
            fmus[i].free2(fmus[i].c);
        else
            fmus[i].free3(fmus[i].c);
        dlclose(fmus[i].so);
    }
    return 0;
}
