/* Small fixed-size linear algebra for the 6x6 systems of the model (Jacobian, mass matrix).
 * Kept in the FMU sources, with no external library, so that the source FMU compiles anywhere
 * from sources/ alone. */
#ifndef SP_LINALG_H
#define SP_LINALG_H

/* LU factorisation with partial pivoting of a 6x6 matrix, in place. Returns 0 on success, -1 when
 * a pivot is below rel_tol times the largest entry of A (numerically singular). */
int sp_lu6(double A[6][6], int piv[6], double rel_tol);
/* Solves A x = b with the factors of sp_lu6; b is overwritten by x. */
void sp_lu6_solve(const double LU[6][6], const int piv[6], double b[6]);

void sp_cross(const double a[3], const double b[3], double out[3]);
double sp_dot(const double a[3], const double b[3]);
void sp_matvec3(const double M[3][3], const double v[3], double out[3]);

#endif
