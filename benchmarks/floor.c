/* floor.c: the cheapest master for the sine scenario, as a lower bound for
 * benchmarks/bench_cosim.py, and the portable C host of tests/test_platforms.py, which
 * compiles it with zig for Windows (run under wine) and aarch64 (run under qemu-aarch64).
 *
 * It loads the Reference, PSMC and Plant FMUs (already extracted) with dlopen/dlsym
 * (Windows: LoadLibraryA/GetProcAddress), instantiates them as psmc_cosim.master does
 * (instances "reference", "controller", "plant", default parameters but the switching
 * gain k when --k is given, start time 0) and runs the master's Gauss-Seidel loop with the
 * same FMI calls per communication step, in the same order and with the same buffer sizes:
 *
 *   get plant outputs (9); get reference outputs (4);
 *   set controller inputs (6), get controller outputs (10);
 *   set plant input u (1), get plant outputs (9);
 *   doStep reference, controller, plant (t_k -> t_k + h).
 *
 * The exchange runs at t_0 .. t_N and the doSteps at t_0 .. t_{N-1}, as in the master.
 * It prints, one "name value" line each: fmi, steps, the wall time of the loop per
 * communication step us_per_step (CLOCK_MONOTONIC, Windows: QueryPerformanceCounter;
 * instantiation excluded), the plant's q and the controller's p and s read at t_N, and
 * max_e1 = max |e1|, sup_s = max |s| over the exchanges at t >= T0 (0 when t_N < T0).
 *
 *   usage: floor [--binaries NAME] [--suffix SUFFIX] [--k K] [--t0 T0] 2|3 DIR [STEPS]  (options anywhere)
 *     DIR/Reference, DIR/PSMC, DIR/Plant: extracted FMUs; STEPS: default 100000
 *     --binaries: folder under binaries/ (default linux64 for FMI 2, x86_64-linux for
 *                 FMI 3; e.g. win64, x86_64-windows, aarch64-linux)
 *     --suffix:   shared-library suffix (default .dll for win* and *-windows, else .so)
 *     --k:        PSMC switching gain k, set before initialization (default: the FMU's)
 *     --t0:       start of the max_e1 / sup_s window in s (default 0.5)
 *   build: python -m ziglang cc -target x86_64-linux-gnu.2.17 -std=c99 -O2 -Wall -Wextra -Werror -I<fmpy>/c-code floor.c -o floor -ldl
 *          (or cc ... for the native platform; -target x86_64-windows-gnu ... -o floor.exe for Windows)
 */
#ifdef _WIN32
#include <windows.h>
#else
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <time.h>
#endif
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

#define H 1e-5
#define DEFAULT_STEPS 100000L
#define DEFAULT_T0 0.5

enum { REF, CTRL, PLANT, N_FMUS };
static const char *const MODEL[N_FMUS] = {"Reference", "PSMC", "Plant"};
static const char *const INSTANCE[N_FMUS] = {"reference", "controller", "plant"};

/* Value references, from the FMUs' modelDescription.xml; inputs in the order of the
 * System's connections, as the master sets them. (PSMC's k is read from the file.) */
static const fmi3ValueReference OUT_VR[N_FMUS][10] = {
    {8, 9, 10, 11},                           /* reference: q_d qd_d qdd_d qddd_d */
    {20, 21, 22, 23, 24, 25, 26, 27, 28, 29}, /* controller: u p pd f_smc s e1 e2 e3 fhat1 dfhat1_dx2 */
    {11, 12, 13, 14, 15, 24, 25, 26, 27},     /* plant: q qd qdd m c q_meas qd_meas f_contact u_applied */
};
static const size_t N_OUT[N_FMUS] = {4, 10, 9};
enum { OUT_P = 1, OUT_S = 4, OUT_E1 = 5 }; /* indices in the controller's OUT_VR */
static const fmi3ValueReference IN_VR[N_FMUS][6] = {
    {0},
    {16, 17, 18, 19, 14, 15}, /* controller: q_d qd_d qdd_d qddd_d q qd */
    {10},                     /* plant: u */
};
static const size_t N_IN[N_FMUS] = {0, 6, 1};

typedef struct {
    int v;           /* FMI version, 2 or 3 */
    const char *dir; /* the extracted FMUs */
    const char *binaries, *suffix;
    long n;
    int set_k;
    double k, t0;
} Options;

#ifdef __GNUC__
__attribute__((noreturn))  /* for clang's -Wsometimes-uninitialized (zig's cc) */
#endif
static void die(const char *fmt, ...) {
    va_list ap;
    fputs("floor: ", stderr);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
    exit(1);
}

/* ---- the platform: shared libraries and the wall clock ---- */
#ifdef _WIN32
typedef HMODULE Library;
typedef LARGE_INTEGER Stamp;

static Library lib_open(char *path) {
    for (char *c = path; *c; c++)
        if (*c == '/') *c = '\\';
    return LoadLibraryA(path);
}

static void *lib_sym(Library lib, const char *name) { return (void *)GetProcAddress(lib, name); }
static void lib_close(Library lib) { FreeLibrary(lib); }

static const char *lib_error(void) {
    static char msg[40];
    snprintf(msg, sizeof msg, "LoadLibrary error %lu", (unsigned long)GetLastError());
    return msg;
}

static Stamp stamp(void) {
    Stamp s;
    QueryPerformanceCounter(&s);
    return s;
}

static double elapsed_us(Stamp a, Stamp b) {
    LARGE_INTEGER f;
    QueryPerformanceFrequency(&f);
    return (double)(b.QuadPart - a.QuadPart) * 1e6 / (double)f.QuadPart;
}
#else
typedef void *Library;
typedef struct timespec Stamp;

static Library lib_open(char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *lib_sym(Library lib, const char *name) { return dlsym(lib, name); }
static void lib_close(Library lib) { dlclose(lib); }
static const char *lib_error(void) { return dlerror(); }

static Stamp stamp(void) {
    Stamp s;
    clock_gettime(CLOCK_MONOTONIC, &s);
    return s;
}

static double elapsed_us(Stamp a, Stamp b) {
    return (double)(b.tv_sec - a.tv_sec) * 1e6 + (double)(b.tv_nsec - a.tv_nsec) * 1e-3;
}
#endif

typedef struct {
    Library so;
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
static double max_e1, sup_s; /* over t >= t0 */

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
    void *f = lib_sym(fmus[i].so, name);
    if (!f) die("%s: no symbol %s", MODEL[i], name);
    return f;
}

/* The value of attribute `attr` of the first element in DIR/MODEL/modelDescription.xml
 * that contains `anchor` (a copy, to free). */
static char *md_attr(const char *dir, int i, const char *anchor, const char *attr) {
    char path[4096], key[64], *xml, *start, *end, *value;
    long size;
    FILE *f;
    snprintf(path, sizeof path, "%s/%s/modelDescription.xml", dir, MODEL[i]);
    if (!(f = fopen(path, "rb"))) die("cannot open %s", path);
    if (fseek(f, 0, SEEK_END) || (size = ftell(f)) < 0 || fseek(f, 0, SEEK_SET)) die("cannot read %s", path);
    if (!(xml = calloc((size_t)size + 1, 1))) die("out of memory");
    if (fread(xml, 1, (size_t)size, f) != (size_t)size) die("cannot read %s", path);
    fclose(f);
    snprintf(key, sizeof key, " %s=\"", attr);
    if (!(start = strstr(xml, anchor)) || !(end = strstr(start, key)) || memchr(start, '>', (size_t)(end - start)) ||
        !(end = strchr(start = end + strlen(key), '"')))
        die("no %s in the element with %s in %s", attr, anchor, path);
    if (!(value = calloc((size_t)(end - start) + 1, 1))) die("out of memory");
    memcpy(value, start, (size_t)(end - start));
    free(xml);
    return value;
}

/* FMI 2: a file URI of DIR/MODEL/resources; FMI 3: its native path with a trailing separator. */
static void resource_location(int v, const char *dir, int i, char *buf, size_t size) {
#ifdef _WIN32
    const char from = v == 2 ? '\\' : '/', to = v == 2 ? '/' : '\\'; /* URIs: '/'; native paths: '\\' */
    snprintf(buf, size, v == 2 ? "file:///%s/%s/resources" : "%s/%s/resources/", dir, MODEL[i]);
    for (char *c = buf; *c; c++)
        if (*c == from) *c = to;
#else
    snprintf(buf, size, v == 2 ? "file://%s/%s/resources" : "%s/%s/resources/", dir, MODEL[i]);
#endif
}

static void instantiate2(const Options *o, int i, const char *token) {
    fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)sym(i, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)sym(i, "fmi2SetupExperiment");
    Fmu *m = &fmus[i];
    char uri[4096];
    fmi2Status s;
    m->get2 = (fmi2GetRealTYPE *)sym(i, "fmi2GetReal");
    m->set2 = (fmi2SetRealTYPE *)sym(i, "fmi2SetReal");
    m->step2 = (fmi2DoStepTYPE *)sym(i, "fmi2DoStep");
    m->free2 = (fmi2FreeInstanceTYPE *)sym(i, "fmi2FreeInstance");
    resource_location(2, o->dir, i, uri, sizeof uri);
    m->c = instantiate(INSTANCE[i], fmi2CoSimulation, token, uri, &CALLBACKS2, fmi2False, fmi2False);
    if (!m->c) die("%s: fmi2Instantiate failed", INSTANCE[i]);
    if ((s = setup(m->c, fmi2False, 0.0, 0.0, fmi2False, 0.0)) != fmi2OK)
        die("%s: fmi2SetupExperiment returned status %d", INSTANCE[i], (int)s);
}

static void instantiate3(const Options *o, int i, const char *token) {
    fmi3InstantiateCoSimulationTYPE *instantiate =
        (fmi3InstantiateCoSimulationTYPE *)sym(i, "fmi3InstantiateCoSimulation");
    Fmu *m = &fmus[i];
    char path[4096];
    m->get3 = (fmi3GetFloat64TYPE *)sym(i, "fmi3GetFloat64");
    m->set3 = (fmi3SetFloat64TYPE *)sym(i, "fmi3SetFloat64");
    m->step3 = (fmi3DoStepTYPE *)sym(i, "fmi3DoStep");
    m->free3 = (fmi3FreeInstanceTYPE *)sym(i, "fmi3FreeInstance");
    resource_location(3, o->dir, i, path, sizeof path);
    m->c = instantiate(INSTANCE[i], token, path, fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0,
                       (fmi3InstanceEnvironment)INSTANCE[i], logger3, NULL);
    if (!m->c) die("%s: fmi3InstantiateCoSimulation failed", INSTANCE[i]);
}

/* Load DIR/MODEL/binaries/BINARIES/MODEL SUFFIX and instantiate it (FMI 2: and
 * fmi2SetupExperiment at t = 0). */
static void open_fmu(const Options *o, int i) {
    char path[4096];
    char *token = md_attr(o->dir, i, "<fmiModelDescription", o->v == 2 ? "guid" : "instantiationToken");
    snprintf(path, sizeof path, "%s/%s/binaries/%s/%s%s", o->dir, MODEL[i], o->binaries, MODEL[i], o->suffix);
    if (!(fmus[i].so = lib_open(path))) die("cannot load %s: %s", path, lib_error());
    if (o->v == 2)
        instantiate2(o, i, token);
    else
        instantiate3(o, i, token);
    free(token);
}

/* Set the controller's switching gain k (Instantiated state, before initialization). */
static void set_k(const Options *o) {
    char *text = md_attr(o->dir, CTRL, " name=\"k\"", "valueReference");
    char *end;
    const fmi3ValueReference vr = (fmi3ValueReference)strtoul(text, &end, 10);
    Fmu *m = &fmus[CTRL];
    int s;
    if (end == text || *end) die("PSMC: bad value reference of k: %s", text);
    free(text);
    s = o->v == 2 ? (int)m->set2(m->c, &vr, 1, &o->k) : (int)m->set3(m->c, &vr, 1, &o->k, 1);
    if (s != 0) die("controller: setting k = %.17g returned status %d", o->k, s);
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
    check(v == 2 ? (int)m->get2(m->c, OUT_VR[i], N_OUT[i], m->out)
                 : (int)m->get3(m->c, OUT_VR[i], N_OUT[i], m->out, N_OUT[i]),
          v, v == 2 ? "GetReal" : "GetFloat64", i, t);
}

static void set_inputs(int v, int i, double t) {
    Fmu *m = &fmus[i];
    check(v == 2 ? (int)m->set2(m->c, IN_VR[i], N_IN[i], m->in)
                 : (int)m->set3(m->c, IN_VR[i], N_IN[i], m->in, N_IN[i]),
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
static void run(int v, long n, double t0) {
    Fmu *ref = &fmus[REF], *ctrl = &fmus[CTRL], *plant = &fmus[PLANT];
    for (long k = 0;; k++) {
        const double t = 0.0 + (double)k * H;
        get_outputs(v, PLANT, t);
        get_outputs(v, REF, t);
        for (int j = 0; j < 4; j++) ctrl->in[j] = ref->out[j];
        ctrl->in[4] = plant->out[5]; /* the controller reads the measured q, qd */
        ctrl->in[5] = plant->out[6];
        set_inputs(v, CTRL, t);
        get_outputs(v, CTRL, t);
        if (t >= t0) {
            if (fabs(ctrl->out[OUT_E1]) > max_e1) max_e1 = fabs(ctrl->out[OUT_E1]);
            if (fabs(ctrl->out[OUT_S]) > sup_s) sup_s = fabs(ctrl->out[OUT_S]);
        }
        plant->in[0] = ctrl->out[0];
        set_inputs(v, PLANT, t);
        get_outputs(v, PLANT, t);
        if (k == n) break;
        for (int i = 0; i < N_FMUS; i++) do_step(v, i, t);
    }
}

static void usage(const char *prog) {
    fprintf(stderr, "usage: %s [--binaries NAME] [--suffix SUFFIX] [--k K] [--t0 T0] 2|3 DIR [STEPS]\n", prog);
    exit(2);
}

static double number(const char *what, const char *text) {
    char *end;
    double x = strtod(text, &end);
    if (end == text || *end) die("%s must be a number, got %s", what, text);
    return x;
}

/* .dll for the Windows folders (win32, win64, x86_64-windows, ...), else .so. */
static const char *default_suffix(const char *binaries) {
    size_t len = strlen(binaries);
    int windows = !strncmp(binaries, "win", 3) || (len >= 8 && !strcmp(binaries + len - 8, "-windows"));
    return windows ? ".dll" : ".so";
}

/* The options, anywhere on the command line, and the positional arguments 2|3 DIR [STEPS]. */
static Options parse_args(int argc, char **argv) {
    Options o = {0, NULL, NULL, NULL, DEFAULT_STEPS, 0, 0.0, DEFAULT_T0};
    char *pos[3], *end;
    int n_pos = 0;
    for (int i = 1; i < argc; i++) {
        if (strncmp(argv[i], "--", 2)) {
            if (n_pos == 3) usage(argv[0]);
            pos[n_pos++] = argv[i];
        } else if (i + 1 == argc) usage(argv[0]);
        else if (!strcmp(argv[i], "--binaries")) o.binaries = argv[++i];
        else if (!strcmp(argv[i], "--suffix")) o.suffix = argv[++i];
        else if (!strcmp(argv[i], "--k")) o.set_k = 1, o.k = number("--k", argv[++i]);
        else if (!strcmp(argv[i], "--t0")) o.t0 = number("--t0", argv[++i]);
        else usage(argv[0]);
    }
    if (n_pos < 2 || (strcmp(pos[0], "2") && strcmp(pos[0], "3"))) usage(argv[0]);
    o.v = pos[0][0] - '0';
    o.dir = pos[1];
    if (n_pos == 3 && ((o.n = strtol(pos[2], &end, 10)) < 1 || *end))
        die("STEPS must be an integer >= 1, got %s", pos[2]);
    if (!o.binaries) o.binaries = o.v == 2 ? "linux64" : "x86_64-linux";
    if (!o.suffix) o.suffix = default_suffix(o.binaries);
    return o;
}

int main(int argc, char **argv) {
    const Options o = parse_args(argc, argv);
    Stamp t0, t1;
    for (int i = 0; i < N_FMUS; i++) open_fmu(&o, i);
    if (o.set_k) set_k(&o);
    for (int i = 0; i < N_FMUS; i++) enter_initialization(o.v, i);
    for (int i = 0; i < N_FMUS; i++) exit_initialization(o.v, i);

    t0 = stamp();
    if (o.v == 2)
        run(2, o.n, o.t0);
    else
        run(3, o.n, o.t0);
    t1 = stamp();

    printf("fmi %d\nsteps %ld\nus_per_step %.6f\n", o.v, o.n, elapsed_us(t0, t1) / (double)o.n);
    printf("q %.17g\np %.17g\ns %.17g\n", fmus[PLANT].out[0], fmus[CTRL].out[OUT_P], fmus[CTRL].out[OUT_S]);
    printf("max_e1 %.17g\nsup_s %.17g\n", max_e1, sup_s);
    for (int i = 0; i < N_FMUS; i++) {
        if (o.v == 2)
            fmus[i].free2(fmus[i].c);
        else
            fmus[i].free3(fmus[i].c);
        lib_close(fmus[i].so);
    }
    return 0;
}
