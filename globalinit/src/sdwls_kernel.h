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
// template, the 28 x 28 real action matrix of multiplication by cos(theta),
// its eigenvalues (re, im), and the eigenvectors (re, im; column k for
// eigenvalue k, column-major) of those with 0 <= im <= real_tolerance and
// |re| <= 1 + real_tolerance (the other columns are zero). Returns false on
// numerical failure.
bool SdWlsActionEigen(const double* M, double* eigenvalues_re,
                      double* eigenvalues_im, double* eigenvectors_re,
                      double* eigenvectors_im, double real_tolerance);

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_GLOBALINIT_SRC_SDWLS_KERNEL_H_
