/* The reference runs' inner loops in C (reference_driver.py builds this file with zig and loads it;
 * reference_runs.py calls it). It is part of the build, not an FMU, so it lives beside the Python
 * that drives it rather than in fmus/.
 *
 * Each function does what its twin in reference_runs.py did step by step, with the same FMI calls in
 * the same order and the same double operations (compiled with -ffp-contract=off: no fused
 * multiply-add), so that the recorded rows are the same doubles:
 *
 *   t_k = start + (double)k * h
 *   replay's inputs at t_k (fmpy's linear interpolation): with i the number of rows whose time is
 *   below t_k, t0 = times[i-1], t1 = times[i], w0 = (t1 - t_k) / (t1 - t0),
 *   x = w0 * x0 + (1 - w0) * x1; the first row before the first time, the last after the last.
 *
 * The FMU's functions come from the library fmpy loaded (their addresses), so this file loads
 * nothing itself. A call's status is or-ed into the step's status as the Python loops did; a row
 * is kept only when that status is at most fmi2Warning/fmi3Warning and every output is finite,
 * else the run ends there, and *failure says which instance, which call and which step. */
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#if defined(_WIN32)
#define EXPORT __declspec(dllexport)
#else
#define EXPORT __attribute__((visibility("default")))
#endif

typedef int (*get2_fn)(void *, const uint32_t *, size_t, double *);
typedef int (*get3_fn)(void *, const uint32_t *, size_t, double *, size_t);
typedef int (*set2_fn)(void *, const uint32_t *, size_t, const double *);
typedef int (*set3_fn)(void *, const uint32_t *, size_t, const double *, size_t);
typedef int (*step2_fn)(void *, double, double, int);
typedef int (*step3_fn)(void *, double, double, bool, bool *, bool *, bool *, double *);

/* One FMU instance: its FMI version (2 or 3), its fmi2Component/fmi3Instance, the addresses of its
 * get (fmi2GetReal, fmi3GetFloat64), set (fmi2SetReal, fmi3SetFloat64) and step (fmi2DoStep,
 * fmi3DoStep) functions, and the value references of one get of every output and one set of every
 * input (FMI 3: an array by its first element) with the number of values each moves. */
typedef struct {
    int32_t version;
    void *instance;
    void *get, *set, *step;
    const uint32_t *out_vr;
    size_t n_out_vr, n_out;
    const uint32_t *in_vr;
    size_t n_in_vr, n_in;
} Fmu;

enum { CALL_GET = 1, CALL_SET = 2, CALL_STEP = 3, NOT_FINITE = 4 };

/* Where a run ended early: step k, the instance's index, the call (CALL_*) and its status. */
typedef struct {
    int64_t step;
    int32_t instance, call, status;
} Failure;

static void note(Failure *failure, int64_t k, int32_t instance, int32_t call, int status) {
    if (status > 1 && failure->call == 0) {
        failure->step = k;
        failure->instance = instance;
        failure->call = call;
        failure->status = status;
    }
}

static int get(const Fmu *f, double *values) {
    if (f->version == 2)
        return ((get2_fn)f->get)(f->instance, f->out_vr, f->n_out_vr, values);
    return ((get3_fn)f->get)(f->instance, f->out_vr, f->n_out_vr, values, f->n_out);
}

static int set(const Fmu *f, const double *values) {
    if (f->version == 2)
        return ((set2_fn)f->set)(f->instance, f->in_vr, f->n_in_vr, values);
    return ((set3_fn)f->set)(f->instance, f->in_vr, f->n_in_vr, values, f->n_in);
}

static int step(const Fmu *f, double t, double h) {
    if (f->version == 2)
        return ((step2_fn)f->step)(f->instance, t, h, 1);
    bool event = false, terminate = false, early = false;
    double last = 0.0;
    return ((step3_fn)f->step)(f->instance, t, h, true, &event, &terminate, &early, &last);
}

static bool finite(const double *x, size_t n) {
    for (size_t i = 0; i < n; i++)
        if (!isfinite(x[i]))
            return false;
    return true;
}

/* reference_runs.record_loop: the m instances in Gauss-Seidel order for n steps of h. The outputs
 * of instance j live in row[offsets[j] .. offsets[j+1]); its inputs in inputs[in_offsets[j] ..
 * in_offsets[j+1]) (their start values on entry), input e of them fed by row[wires[e]] (-1: held).
 * At each step the instances first[0 .. n_first) get their outputs (those an earlier instance reads),
 * then each instance in turn gets its inputs set (if it has any) and its outputs read; at each of the
 * sorted steps keep[] the row goes to rows[], then every instance steps. Returns the rows kept. */
EXPORT int64_t psmc_record_loop(const Fmu *fmus, int32_t m, const int32_t *first, int32_t n_first,
                                const int64_t *offsets, const int64_t *in_offsets, const int64_t *wires,
                                double *inputs, double start, double h, int64_t n, const int64_t *keep,
                                int64_t n_keep, double *row, double *rows, Failure *failure) {
    size_t width = (size_t)offsets[m];
    int64_t next = 0, count = 0;
    for (int64_t k = 0; k <= n; k++) {
        double t = start + (double)k * h;
        int status = 0;
        Failure now = {0, 0, 0, 0};
        for (int32_t a = 0; a < n_first; a++) {
            int s = get(&fmus[first[a]], row + offsets[first[a]]);
            note(&now, k, first[a], CALL_GET, s);
            status |= s;
        }
        for (int32_t j = 0; j < m; j++) {
            if (fmus[j].n_in > 0) {
                for (int64_t e = in_offsets[j]; e < in_offsets[j + 1]; e++)
                    if (wires[e] >= 0)
                        inputs[e] = row[wires[e]];
                int s = set(&fmus[j], inputs + in_offsets[j]);
                note(&now, k, j, CALL_SET, s);
                status |= s;
            }
            int s = get(&fmus[j], row + offsets[j]);
            note(&now, k, j, CALL_GET, s);
            status |= s;
        }
        while (next < n_keep && keep[next] < k)
            next++;
        if (next < n_keep && keep[next] == k) {
            if (status > 1 || !finite(row, width)) {
                if (now.call == 0)
                    now = (Failure){k, -1, NOT_FINITE, status};
                *failure = now;
                return count;
            }
            memcpy(rows + (size_t)count * width, row, width * sizeof(double));
            count++;
        }
        if (k < n)
            for (int32_t j = 0; j < m; j++)
                step(&fmus[j], t, h);   /* its status is not looked at, as in the Python loop */
    }
    return count;
}

/* The inputs at time t (see the top of this file); *below is the number of times[] below t of the
 * previous call (t only grows between calls). */
static void inputs_at(const double *times, int64_t n_times, const double *table, size_t n_in, double t,
                      int64_t *below, double *values) {
    int64_t i = *below;
    while (i < n_times && times[i] < t)
        i++;
    *below = i;
    if (i == 0 || i == n_times) {
        memcpy(values, table + (size_t)(i == 0 ? 0 : n_times - 1) * n_in, n_in * sizeof(double));
        return;
    }
    double t0 = times[i - 1], t1 = times[i];
    double w0 = (t1 - t) / (t1 - t0);
    const double *x0 = table + (size_t)(i - 1) * n_in, *x1 = table + (size_t)i * n_in;
    for (size_t e = 0; e < n_in; e++)
        values[e] = w0 * x0[e] + (1 - w0) * x1[e];
}

/* reference_runs.replay: one instance alone for n steps of h, its inputs (if table is not NULL; rows
 * of n_in values at the sorted times[0 .. n_times)) set at each t_k, its outputs read at every
 * every-th step and the last into rows[]. The status is or-ed over blocks of BLOCK steps, as the
 * Python loop did. Returns the rows kept. */
#define BLOCK 4096
EXPORT int64_t psmc_replay(const Fmu *f, double start, double h, int64_t n, int64_t every, const double *times,
                           int64_t n_times, const double *table, double *values, double *out, double *rows,
                           Failure *failure) {
    int status = 0;
    Failure now = {0, 0, 0, 0};
    int64_t below = 0, count = 0;
    for (int64_t k = 0; k <= n; k++) {
        if (k % BLOCK == 0) {
            status = 0;
            now = (Failure){0, 0, 0, 0};
        }
        double t = start + (double)k * h;
        if (table != NULL) {
            inputs_at(times, n_times, table, f->n_in, t, &below, values);
            int s = set(f, values);
            note(&now, k, 0, CALL_SET, s);
            status |= s;
        }
        if (k % every == 0 || k == n) {
            int s = get(f, out);
            note(&now, k, 0, CALL_GET, s);
            status |= s;
            if (status > 1 || !finite(out, f->n_out)) {
                if (now.call == 0)
                    now = (Failure){k, 0, NOT_FINITE, status};
                *failure = now;
                return count;
            }
            memcpy(rows + (size_t)count * f->n_out, out, f->n_out * sizeof(double));
            count++;
        }
        if (k < n) {
            int s = step(f, t, h);
            note(&now, k, 0, CALL_STEP, s);
            status |= s;
        }
    }
    return count;
}
