// rangepose internal: the numerical kernel of the SD-WLS solver.
//
// Kept in its own translation unit (sdwls_kernel.cc) with its own copy of
// Eigen in a private namespace, so that it can be compiled with AVX2/FMA
// without sharing any template code with the rest of the program (Ceres and
// other Eigen users compiled without them). The interface is plain arrays.
#ifndef RANGEPOSE_GLOBALINIT_SRC_SDWLS_KERNEL_H_
#define RANGEPOSE_GLOBALINIT_SRC_SDWLS_KERNEL_H_

namespace rangepose {
namespace internal {

constexpr int kSdWlsBasisSize = 28;

// From the 8 x 8 SD-WLS data matrix M (column-major), builds the elimination
// template, the 28 x 28 real action matrix of multiplication by cos(theta),
// its eigenvalues (re, im), and for those with 0 <= im <= real_tolerance a
// real eigenvector (re; im is zero; column k for eigenvalue k,
// column-major; the other columns are zero). Returns false on numerical
// failure.
bool SdWlsActionEigen(const double* M, double* eigenvalues_re,
                      double* eigenvalues_im, double* eigenvectors_re,
                      double* eigenvectors_im, double real_tolerance);

}  // namespace internal
}  // namespace rangepose

#endif  // RANGEPOSE_GLOBALINIT_SRC_SDWLS_KERNEL_H_
