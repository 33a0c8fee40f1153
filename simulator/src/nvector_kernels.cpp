#include "hexapod/sim/nvector_kernels.hpp"

#include <nvector/nvector_serial.h>

#include <algorithm>
#include <cmath>

namespace hexapod::sim {

namespace {

sunindextype length(N_Vector v) { return NV_LENGTH_S(v); }
double* data(N_Vector v) { return NV_DATA_S(v); }

void linearSum(sunrealtype a, N_Vector x, sunrealtype b, N_Vector y, N_Vector z) {
  const sunindextype n = length(z);
  const double* xd = data(x);
  const double* yd = data(y);
  double* zd = data(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = a * xd[i] + b * yd[i];
}

void constant(sunrealtype c, N_Vector z) {
  double* zd = data(z);
  std::fill(zd, zd + length(z), c);
}

void product(N_Vector x, N_Vector y, N_Vector z) {
  const sunindextype n = length(z);
  const double* xd = data(x);
  const double* yd = data(y);
  double* zd = data(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] * yd[i];
}

void scale(sunrealtype c, N_Vector x, N_Vector z) {
  const sunindextype n = length(z);
  const double* xd = data(x);
  double* zd = data(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = c * xd[i];
}

void absolute(N_Vector x, N_Vector z) {
  const sunindextype n = length(z);
  const double* xd = data(x);
  double* zd = data(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = std::abs(xd[i]);
}

void inverse(N_Vector x, N_Vector z) {
  const sunindextype n = length(z);
  const double* xd = data(x);
  double* zd = data(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = 1.0 / xd[i];
}

void addConstant(N_Vector x, sunrealtype b, N_Vector z) {
  const sunindextype n = length(z);
  const double* xd = data(x);
  double* zd = data(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] + b;
}

sunrealtype maxNorm(N_Vector x) {
  const sunindextype n = length(x);
  const double* xd = data(x);
  double m = 0;
  for (sunindextype i = 0; i < n; ++i) m = std::max(m, std::abs(xd[i]));
  return m;
}

sunrealtype wrmsNorm(N_Vector x, N_Vector w) {
  const sunindextype n = length(x);
  const double* xd = data(x);
  const double* wd = data(w);
  double sum = 0;
  for (sunindextype i = 0; i < n; ++i) {
    const double p = xd[i] * wd[i];
    sum += p * p;
  }
  return std::sqrt(sum / static_cast<double>(n));
}

// z = sum_j c_j X_j; z may be X_0.
int linearCombination(int nv, sunrealtype* c, N_Vector* X, N_Vector z) {
  const sunindextype n = length(z);
  double* zd = data(z);
  const double* x0 = data(X[0]);
  for (sunindextype i = 0; i < n; ++i) zd[i] = c[0] * x0[i];
  for (int j = 1; j < nv; ++j) {
    const double* xj = data(X[j]);
    const double cj = c[j];
    for (sunindextype i = 0; i < n; ++i) zd[i] += cj * xj[i];
  }
  return 0;
}

// Z_j = a_j x + Y_j; Z_j may be Y_j.
int scaleAddMulti(int nv, sunrealtype* a, N_Vector x, N_Vector* Y, N_Vector* Z) {
  const sunindextype n = length(x);
  const double* xd = data(x);
  for (int j = 0; j < nv; ++j) {
    const double* yd = data(Y[j]);
    double* zd = data(Z[j]);
    const double aj = a[j];
    for (sunindextype i = 0; i < n; ++i) zd[i] = aj * xd[i] + yd[i];
  }
  return 0;
}

// Z_j = a X_j + b Y_j.
int linearSumArray(int nv, sunrealtype a, N_Vector* X, sunrealtype b, N_Vector* Y, N_Vector* Z) {
  for (int j = 0; j < nv; ++j) linearSum(a, X[j], b, Y[j], Z[j]);
  return 0;
}

// Z_j = c_j X_j.
int scaleArray(int nv, sunrealtype* c, N_Vector* X, N_Vector* Z) {
  for (int j = 0; j < nv; ++j) scale(c[j], X[j], Z[j]);
  return 0;
}

}  // namespace

void useProjectVectorKernels(N_Vector v) {
  N_Vector_Ops ops = v->ops;
  ops->nvlinearsum = linearSum;
  ops->nvconst = constant;
  ops->nvprod = product;
  ops->nvscale = scale;
  ops->nvabs = absolute;
  ops->nvinv = inverse;
  ops->nvaddconst = addConstant;
  ops->nvmaxnorm = maxNorm;
  ops->nvwrmsnorm = wrmsNorm;
  ops->nvlinearcombination = linearCombination;
  ops->nvscaleaddmulti = scaleAddMulti;
  ops->nvlinearsumvectorarray = linearSumArray;
  ops->nvscalevectorarray = scaleArray;
}

}  // namespace hexapod::sim
