/* Operand decoding and helpers shared by the FMI fuzz harnesses (see fuzz_common.h). */
#include "fuzz_common.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* In-range integers above this are not drawn: Plant's n_sub (up to 1e6 RK4 sub-steps)
 * would make one doStep take a fifth of a second and the fuzzer crawl. */
#define MAX_IN_RANGE_INT 4096

uint8_t in_u8(Input *in) {
    uint8_t b;
    if (in->n == 0) return 0;
    b = *in->p++;
    in->n--;
    return b;
}

uint32_t in_u32(Input *in) {
    uint32_t x = 0;
    for (int i = 0; i < 4; i++) x = x << 8 | in_u8(in);
    return x;
}

double in_f64(Input *in) {
    uint64_t bits = 0;
    double x;
    for (int i = 0; i < 8; i++) bits = bits << 8 | in_u8(in);
    memcpy(&x, &bits, sizeof x);
    return x;
}

int in_bool(Input *in) { return in_u8(in) & 1; }

size_t in_count(Input *in, size_t max) { return in_u8(in) % (max + 1); }

static const VarInfo *info_of(unsigned vr) { return vr < N_VARIABLES ? &VARIABLES[vr] : NULL; }

static double special(uint8_t b) {
    static const double menu[] = {0.0, -0.0, 1.0, -1.0, 0.5, 1e-3, 2.0, 1e300, -1e300, DBL_MAX, -DBL_MAX,
                                  DBL_MIN, 4.9406564584124654e-324, INFINITY, -INFINITY, NAN, 1e9, -1e-9};
    return menu[b % (sizeof menu / sizeof menu[0])];
}

/* The variable's start, bounds and their floating-point neighbours. */
static double near_bounds(const VarInfo *info, uint8_t b) {
    switch (b % 7) {
    case 0: return info->start;
    case 1: return info->min;
    case 2: return info->max;
    case 3: return nextafter(info->min, -INFINITY);
    case 4: return nextafter(info->min, INFINITY);
    case 5: return nextafter(info->max, INFINITY);
    default: return nextafter(info->max, -INFINITY);
    }
}

double in_real(Input *in, unsigned vr) {
    const VarInfo *info = info_of(vr);
    uint8_t b = in_u8(in);
    if (b < 64) return special(b);
    if (b < 128 && info) return near_bounds(info, b);
    if (b < 192) return (double)((int)b - 160) / 4.0; /* small values, -8 .. 7.75 */
    return in_f64(in);
}

static int32_t int_near_bounds(const VarInfo *info, uint8_t b) {
    const double lo = fmax(info->min, -2147483648.0), hi = fmin(info->max, 2147483647.0);
    switch (b % 5) {
    case 0: return (int32_t)fmax(-2147483648.0, fmin(info->start, MAX_IN_RANGE_INT)); /* a Real's start may be -DBL_MAX */
    case 1: return (int32_t)lo;
    case 2: return hi <= MAX_IN_RANGE_INT ? (int32_t)hi : (int32_t)lo + 1;
    case 3: return lo > -2147483648.0 ? (int32_t)lo - 1 : INT32_MIN;
    default: return hi < 2147483647.0 ? (int32_t)hi + 1 : INT32_MAX;
    }
}

int32_t in_int(Input *in, unsigned vr) {
    const VarInfo *info = info_of(vr);
    uint8_t b = in_u8(in);
    if (b < 96 && info) return int_near_bounds(info, b);
    if (b < 112) return b & 1 ? INT32_MIN : INT32_MAX;
    return (int32_t)b - 176; /* -64 .. 79 */
}

unsigned in_vr(Input *in) {
    uint8_t b = in_u8(in);
    if (b < 224) return b % N_VARIABLES;
    switch (b % 4) {
    case 0: return N_VARIABLES;
    case 1: return UINT32_MAX;
    case 2: return 0x80000000u;
    default: return in_u32(in);
    }
}

double in_step(Input *in) {
    uint8_t b = in_u8(in);
    static const double usual[] = {1e-3, 1e-2, 1e-4, 0.1, 1.0, 1e-6};
    if (b < 128) return usual[b % (sizeof usual / sizeof usual[0])];
    if (b < 224) return special(b);
    return in_f64(in);
}

double in_time(Input *in, double now) {
    uint8_t b = in_u8(in);
    if (b < 128) return now;
    switch (b % 8) {
    case 0: return now + 1e-12;
    case 1: return now - 1e-12;
    case 2: return now + 1e-3;
    case 3: return now - 1.0;
    case 4: return nextafter(now, INFINITY);
    case 5: return special(in_u8(in));
    case 6: return -now;
    default: return in_f64(in);
    }
}

const char *in_string(Input *in, char *buf, size_t cap, int allow_null) {
    static const char *const fixed[] = {"", "logStatusError", "logStatusWarning", "logEvents", "%s%n%d%%", "x"};
    uint8_t b = in_u8(in);
    size_t n;
    if (b < 32 && allow_null) return NULL;
    if (b < 128) return fixed[b % (sizeof fixed / sizeof fixed[0])];
    n = in_count(in, cap - 1);
    for (size_t i = 0; i < n; i++) buf[i] = (char)in_u8(in);
    buf[n] = '\0';
    return buf;
}

void *in_array(Input *in, size_t n, size_t elem_size) {
    void *a;
    if (in_u8(in) < 16) return NULL;
    a = malloc(n * elem_size); /* n = 0: (mostly) a valid pointer to no element at all */
    fuzz_require(a != NULL || n == 0, "harness allocation");
    if (a) memset(a, 0, n * elem_size);
    return a;
}

unsigned *in_vrs(Input *in, size_t n) {
    unsigned *vrs = in_array(in, n, sizeof *vrs);
    for (size_t i = 0; vrs && i < n; i++) vrs[i] = in_vr(in);
    return vrs;
}

size_t in_size_near(Input *in, size_t size) {
    const uint8_t b = in_u8(in);
    if (b < 160) return size;
    if (b < 176) return size + 1;
    if (b < 192) return size ? size - 1 : 0;
    if (b < 208) return 0;
    return b;
}

/* Flip bits of one byte, or overwrite the j-th 8 bytes (where a double of the state most
 * likely is) with a special value or a raw double. */
static void corrupt(Input *in, unsigned char *bytes, size_t size) {
    const uint8_t mode = in_u8(in);
    double x;
    if (mode < 128 || size < sizeof x) {
        const size_t high = in_u8(in), at = (high << 8 | in_u8(in)) % size;
        bytes[at] ^= in_u8(in);
        return;
    }
    x = in_real(in, N_VARIABLES);
    memcpy(bytes + in_u8(in) % (size / sizeof x) * sizeof x, &x, sizeof x);
}

unsigned char *in_state_bytes(Input *in, const unsigned char *serialized, size_t serialized_size, size_t *size) {
    const int raw = in_u8(in) >= 224 || !serialized;
    unsigned char *bytes;
    *size = raw ? in_count(in, 255) : in_size_near(in, serialized_size);
    bytes = in_array(in, *size, 1);
    if (!bytes) return NULL;
    for (size_t i = 0; i < *size; i++) bytes[i] = raw ? in_u8(in) : i < serialized_size ? serialized[i] : 0;
    for (size_t n = in_count(in, 3); *size && n > 0; n--) corrupt(in, bytes, *size);
    return bytes;
}

/* ------------------------------------------------------------ allocation failures */
void *__real_malloc(size_t n);
void *__real_calloc(size_t n, size_t size);
void *__wrap_malloc(size_t n);
void *__wrap_calloc(size_t n, size_t size);

static int fail_countdown = -1;

static int allocation_fails(void) {
    if (fail_countdown < 0) return 0;
    return fail_countdown-- == 0;
}

void *__wrap_malloc(size_t n) { return allocation_fails() ? NULL : __real_malloc(n); }
void *__wrap_calloc(size_t n, size_t size) { return allocation_fails() ? NULL : __real_calloc(n, size); }

void fuzz_fail_allocation(int k) { fail_countdown = k; }
void fuzz_allow_allocations(void) { fail_countdown = -1; }

void fuzz_maybe_fail_allocation(Input *in) {
    uint8_t b = in_u8(in);
    fuzz_fail_allocation(b >= 224 ? b % 3 : -1);
}

/* ------------------------------------------------------------ invariants */
void fuzz_require(int ok, const char *what) {
    if (ok) return;
    fprintf(stderr, "fuzz: invariant broken: %s\n", what);
    abort();
}

void fuzz_check_message(const char *message, int printf_format) {
    fuzz_require(message != NULL, "log message is not NULL");
    fuzz_require(memchr(message, '\0', 4096) != NULL, "log message is shorter than 4096 bytes"); /* stops at the NUL */
    if (printf_format) fuzz_require(strchr(message, '%') == NULL, "FMI 2 log message (a printf format) holds no '%'");
}

void fuzz_trace(const char *fmt, ...) {
    static int on = -1;
    va_list args;
    if (on < 0) on = getenv("FUZZ_TRACE") != NULL;
    if (!on) return;
    va_start(args, fmt);
    vfprintf(stderr, fmt, args);
    va_end(args);
    fputc('\n', stderr);
}
