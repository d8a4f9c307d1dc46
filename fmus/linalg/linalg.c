/* Dense LU with partial pivoting and matrix-vector products (linalg.h). */
#include <math.h>
#include <string.h>

#include "linalg.h"

static int all_finite(int count, const double *x) {
    for (int i = 0; i < count; i++)
        if (!isfinite(x[i])) return 0;
    return 1;
}

/* Row of the largest |a[i][k]|, i >= k (the first one on ties). */
static int pivot_row(int n, const double *a, int k) {
    int best = k;
    for (int i = k + 1; i < n; i++)
        if (fabs(a[i * n + k]) > fabs(a[best * n + k])) best = i;
    return best;
}

static void swap_rows(int cols, double *a, int r, int s) {
    for (int j = 0; j < cols; j++) {
        const double x = a[r * cols + j];
        a[r * cols + j] = a[s * cols + j];
        a[s * cols + j] = x;
    }
}

/* Doolittle elimination, column by column: for k = 0..n-1 swap the pivot row up, then
 * l_ik = a_ik / a_kk and a_ij -= l_ik a_kj for i, j > k. */
int lu_factor(int n, double *a, int *piv) {
    if (n < 1 || n > LINALG_MAX_N || !all_finite(n * n, a)) return 1;
    for (int k = 0; k < n; k++) {
        piv[k] = pivot_row(n, a, k);
        if (piv[k] != k) swap_rows(n, a, k, piv[k]);
        if (a[k * n + k] == 0.0) return 1;
        for (int i = k + 1; i < n; i++) {
            const double l = a[i * n + k] / a[k * n + k];
            a[i * n + k] = l;
            for (int j = k + 1; j < n; j++) a[i * n + j] -= l * a[k * n + j];
        }
    }
    return 0;
}

/* Apply the row swaps to B, then L·Y = P·B forward and U·X = Y backward, column by column:
 * y_i = b_i - sum_{k<i} l_ik y_k,  x_i = (y_i - sum_{k>i} u_ik x_k) / u_ii. */
int lu_solve_many(int n, const double *lu, const int *piv, int m, double *b) {
    if (n < 1 || n > LINALG_MAX_N || m < 1) return 1;
    for (int k = 0; k < n; k++)
        if (piv[k] != k) swap_rows(m, b, k, piv[k]);
    for (int j = 0; j < m; j++) {
        for (int i = 1; i < n; i++)
            for (int k = 0; k < i; k++) b[i * m + j] -= lu[i * n + k] * b[k * m + j];
        for (int i = n - 1; i >= 0; i--) {
            for (int k = i + 1; k < n; k++) b[i * m + j] -= lu[i * n + k] * b[k * m + j];
            b[i * m + j] /= lu[i * n + i];
        }
    }
    return all_finite(n * m, b) ? 0 : 1;
}

int lu_solve(int n, const double *lu, const int *piv, double *b) { return lu_solve_many(n, lu, piv, 1, b); }

int linalg_solve(int n, const double *a, double *b) {
    double lu[LINALG_MAX_N * LINALG_MAX_N];
    int piv[LINALG_MAX_N];
    if (n < 1 || n > LINALG_MAX_N) return 1;
    memcpy(lu, a, sizeof(double) * (size_t)(n * n));
    return lu_factor(n, lu, piv) || lu_solve(n, lu, piv, b);
}

int mat_vec(int n, const double *a, const double *x, double *y) {
    for (int i = 0; i < n; i++) {
        y[i] = a[i * n] * x[0];
        for (int j = 1; j < n; j++) y[i] += a[i * n + j] * x[j];
    }
    return all_finite(n, y) ? 0 : 1;
}

int mat_vec_add(int n, const double *a, const double *x, double *y) {
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) y[i] += a[i * n + j] * x[j];
    return all_finite(n, y) ? 0 : 1;
}
