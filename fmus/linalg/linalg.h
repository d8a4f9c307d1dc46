/* Small dense linear algebra for the n-DOF models (n <= LINALG_MAX_N), row-major n x n.
 *
 * LU with partial pivoting: P·A = L·U, L unit lower triangular, U upper triangular, both in
 * place of A; piv[i] is the row swapped with row i at elimination step i. Every function
 * that factors or solves returns 0, or non-zero when the matrix is singular (a zero pivot)
 * or holds a non-finite number, or the solution is not finite: the caller logs and fails.
 *
 * For n = 1 every routine reduces to the one scalar operation it replaces (x = b / a,
 * y = a·x), so that a 1-DOF model rounds exactly as a scalar one. */
#ifndef PSMC_LINALG_H
#define PSMC_LINALG_H

#define LINALG_MAX_N 12

/* Factor a (n x n) in place: P·A = L·U. */
int lu_factor(int n, double *a, int *piv);

/* Solve A·X = B for m right-hand sides: b is n x m row-major (column j = right-hand side j),
 * overwritten by X; lu, piv from lu_factor. */
int lu_solve_many(int n, const double *lu, const int *piv, int m, double *b);

/* Solve A·x = b for one right-hand side (b of length n, overwritten by x). */
int lu_solve(int n, const double *lu, const int *piv, double *b);

/* Solve A·x = b without keeping the factors: a is copied, not changed. */
int linalg_solve(int n, const double *a, double *b);

/* y = A·x (y must not alias x); each sum starts from its first product. */
int mat_vec(int n, const double *a, const double *x, double *y);

/* y += A·x (y must not alias x), adding the products in column order. */
int mat_vec_add(int n, const double *a, const double *x, double *y);

#endif
