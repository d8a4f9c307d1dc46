/* Shared parts of the FMI fuzz harnesses (fuzz_fmi2.c, fuzz_fmi3.c): reading the input
 * bytes as operands, the menus of awkward values, exactly-sized heap arrays and the
 * allocation-failure injection.
 *
 * The input is a sequence of operations: one opcode byte, then that operation's operands.
 * Past the end of the input every read returns 0, so any byte string is a valid input.
 *
 * Arrays ("NULL or short arrays wherever a caller could pass them"): every array handed to
 * the FMU is a heap block of exactly the length its own count claims (or NULL), so that
 * AddressSanitizer reports any access past it. A count larger than the array it describes
 * would be undefined behaviour in the caller, so it is never generated. FMI 3 passes two
 * counts (nValueReferences, nValues): there the two arrays get independently drawn counts,
 * each array as long as its own count says, so the FMU can overrun one only by trusting
 * the other count instead of checking that both agree. FMI 2 has one count for both.
 *
 * Allocation failures: the FMU's sources are compiled unchanged; the link wraps malloc and
 * calloc (-Wl,--wrap=malloc,--wrap=calloc) so that an operation can make the FMU's k-th
 * allocation in its next call return NULL. Only the FMU's own calls are ever failed. */
#ifndef FUZZ_COMMON_H
#define FUZZ_COMMON_H

#include <stddef.h>
#include <stdint.h>

#include "instance.h" /* the FMU's own: config.h (token, N_VARIABLES, VR_time) and VARIABLES */

#define MAX_ARRAY 8 /* longest value-reference array the harness passes */

typedef struct {
    const uint8_t *p;
    size_t n;
} Input;

uint8_t in_u8(Input *in);
uint32_t in_u32(Input *in);
double in_f64(Input *in);
int in_bool(Input *in);
size_t in_count(Input *in, size_t max); /* 0..max */

/* A value for variable vr (its range, start and neighbours when vr is known) or any value
 * from the menu of specials (NaN, inf, huge, denormal, -0) and raw doubles. */
double in_real(Input *in, unsigned vr);
int32_t in_int(Input *in, unsigned vr);
unsigned in_vr(Input *in); /* mostly a known vr, sometimes N_VARIABLES, UINT32_MAX, raw */
double in_step(Input *in); /* communicationStepSize: 0, negative, tiny, huge, NaN, inf */
/* A time near `now` (the FMU's time): now itself, slightly or far off, NaN, inf, raw. */
double in_time(Input *in, double now);

/* A NUL-terminated string: a fixed choice or bytes from the input (may hold '%'); NULL too
 * when allow_null. The result is valid until the next call with the same buf. */
const char *in_string(Input *in, char *buf, size_t cap, int allow_null);

/* Exactly-sized heap arrays (see above); NULL when n is drawn as "no array". */
void *in_array(Input *in, size_t n, size_t elem_size);
unsigned *in_vrs(Input *in, size_t n); /* filled with in_vr */

/* Serialized FMU states: a size near `size` (exact, one off, zero, small), and the bytes
 * to deserialize: the last serialized ones (NULL: none yet), resized and corrupted, or raw
 * input bytes; NULL when drawn as "no array". *size is the length of the result. */
size_t in_size_near(Input *in, size_t size);
unsigned char *in_state_bytes(Input *in, const unsigned char *serialized, size_t serialized_size, size_t *size);

/* Allocation failure injection: the next FMU allocation number k (0 = the first) fails. */
void fuzz_fail_allocation(int k);
void fuzz_allow_allocations(void);
void fuzz_maybe_fail_allocation(Input *in); /* reads one byte: mostly no failure */

/* Harness invariants: abort() with a message when broken (libFuzzer reports a crash). */
void fuzz_require(int ok, const char *what);
void fuzz_check_message(const char *message, int printf_format); /* non-NULL, bounded, no '%' */
void fuzz_trace(const char *fmt, ...);                            /* to stderr when FUZZ_TRACE is set */

#endif
