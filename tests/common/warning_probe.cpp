// Compiled by ctest, not linked (tests/common/CMakeLists.txt): with the
// project's own flags, Eigen's vectorised code must compile without a single
// diagnostic, and a real warning in project code must still surface (and
// fail under -Werror) — the AVX-512 intrinsics workaround may silence the
// intrinsics header only.
#include <Eigen/Dense>

double probe(const Eigen::MatrixXd& a, const Eigen::VectorXd& b, int c) {
  Eigen::VectorXd x = a.llt().solve(b);
  double sum = x.array().exp().sum();
#ifdef HEXAPOD_PROBE_WARNING
  double uninitialised;
  if (c > 0) uninitialised = sum;
  sum += uninitialised;
#endif
  return sum + c;
}
