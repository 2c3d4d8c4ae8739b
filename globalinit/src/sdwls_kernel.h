// rangepose internal: the numerical kernel of the SD-WLS solver.
//
// Kept in its own translation unit (sdwls_kernel.cc), compiled with default
// flags; its elimination loop (no Eigen inside) is compiled for AVX2 and for
// the baseline and picked at run time (RANGEPOSE_KERNEL_DISPATCH). The
// interface is plain arrays.
#ifndef RANGEPOSE_GLOBALINIT_SRC_SDWLS_KERNEL_H_
#define RANGEPOSE_GLOBALINIT_SRC_SDWLS_KERNEL_H_

namespace rangepose {
namespace internal {

constexpr int kSdWlsBasisSize = 28;

// From the 8 x 8 SD-WLS data matrix M (column-major), builds the elimination
// template and the 28 x 28 real action matrix of multiplication by
// cos(theta), and returns its eigenpairs that can belong to a real solution:
// eigenvalues (re, im) with 0 <= im <= real_tolerance and
// |re| <= 1 + real_tolerance, eigenvectors (re, im; column k for eigenvalue
// k, column-major). Arrays hold kSdWlsBasisSize (vectors: squared) entries.
// With `real_only`, the real eigenvalues alone are found from the
// characteristic polynomial (Hessenberg form, Hyman's method) and the full
// eigen-decomposition is the fallback when that root set may be incomplete;
// `full_decomposition` says which path ran. Returns the number of eigenpairs
// written, or -1 on numerical failure.
int SdWlsActionRoots(const double* M, double real_tolerance, bool real_only,
                     double* roots_re, double* roots_im, double* vectors_re,
                     double* vectors_im, bool* full_decomposition);

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_GLOBALINIT_SRC_SDWLS_KERNEL_H_
