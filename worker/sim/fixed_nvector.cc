#include "worker/sim/fixed_nvector.h"

#include <cmath>

namespace perch::sim {
namespace {

constexpr int kN = kFixedVectorLength;

inline double* D(N_Vector v) { return NV_DATA_S(v); }

// ---------------------------------------------------------------------------------------
// Standard operations, each as nvector_serial computes it (special cases included: they
// round differently, e.g. c (x + y) versus c x + c y).

void LinearSum(sunrealtype a, N_Vector x, sunrealtype b, N_Vector y, N_Vector z) {
  const double* xd = D(x);
  const double* yd = D(y);
  double* zd = D(z);
  if (b == 1.0 && z == y) {  // y <- a x + y
    if (a == 1.0) {
      for (int i = 0; i < kN; ++i) zd[i] += xd[i];
    } else if (a == -1.0) {
      for (int i = 0; i < kN; ++i) zd[i] -= xd[i];
    } else {
      for (int i = 0; i < kN; ++i) zd[i] += a * xd[i];
    }
    return;
  }
  if (a == 1.0 && z == x) {  // x <- b y + x
    if (b == 1.0) {
      for (int i = 0; i < kN; ++i) zd[i] += yd[i];
    } else if (b == -1.0) {
      for (int i = 0; i < kN; ++i) zd[i] -= yd[i];
    } else {
      for (int i = 0; i < kN; ++i) zd[i] += b * yd[i];
    }
    return;
  }
  if (a == 1.0 && b == 1.0) {
    for (int i = 0; i < kN; ++i) zd[i] = xd[i] + yd[i];
    return;
  }
  if (a == 1.0 && b == -1.0) {
    for (int i = 0; i < kN; ++i) zd[i] = xd[i] - yd[i];
    return;
  }
  if (a == -1.0 && b == 1.0) {
    for (int i = 0; i < kN; ++i) zd[i] = yd[i] - xd[i];
    return;
  }
  if (a == 1.0) {  // z = b y + x
    for (int i = 0; i < kN; ++i) zd[i] = (b * yd[i]) + xd[i];
    return;
  }
  if (b == 1.0) {  // z = a x + y
    for (int i = 0; i < kN; ++i) zd[i] = (a * xd[i]) + yd[i];
    return;
  }
  if (a == -1.0) {  // z = b y - x
    for (int i = 0; i < kN; ++i) zd[i] = (b * yd[i]) - xd[i];
    return;
  }
  if (b == -1.0) {  // z = a x - y
    for (int i = 0; i < kN; ++i) zd[i] = (a * xd[i]) - yd[i];
    return;
  }
  if (a == b) {
    for (int i = 0; i < kN; ++i) zd[i] = a * (xd[i] + yd[i]);
    return;
  }
  if (a == -b) {
    for (int i = 0; i < kN; ++i) zd[i] = a * (xd[i] - yd[i]);
    return;
  }
  for (int i = 0; i < kN; ++i) zd[i] = (a * xd[i]) + (b * yd[i]);
}

void Const(sunrealtype c, N_Vector z) {
  double* zd = D(z);
  for (int i = 0; i < kN; ++i) zd[i] = c;
}

void Prod(N_Vector x, N_Vector y, N_Vector z) {
  const double* xd = D(x);
  const double* yd = D(y);
  double* zd = D(z);
  for (int i = 0; i < kN; ++i) zd[i] = xd[i] * yd[i];
}

void Div(N_Vector x, N_Vector y, N_Vector z) {
  const double* xd = D(x);
  const double* yd = D(y);
  double* zd = D(z);
  for (int i = 0; i < kN; ++i) zd[i] = xd[i] / yd[i];
}

// c x for c = 1 and -1 is exact, as the serial vector's copy and negation are.
void Scale(sunrealtype c, N_Vector x, N_Vector z) {
  const double* xd = D(x);
  double* zd = D(z);
  if (c == 1.0) {
    if (z != x)
      for (int i = 0; i < kN; ++i) zd[i] = xd[i];
  } else if (c == -1.0) {
    for (int i = 0; i < kN; ++i) zd[i] = -xd[i];
  } else {
    for (int i = 0; i < kN; ++i) zd[i] = c * xd[i];
  }
}

void Abs(N_Vector x, N_Vector z) {
  const double* xd = D(x);
  double* zd = D(z);
  for (int i = 0; i < kN; ++i) zd[i] = std::fabs(xd[i]);
}

void Inv(N_Vector x, N_Vector z) {
  const double* xd = D(x);
  double* zd = D(z);
  for (int i = 0; i < kN; ++i) zd[i] = 1.0 / xd[i];
}

void AddConst(N_Vector x, sunrealtype b, N_Vector z) {
  const double* xd = D(x);
  double* zd = D(z);
  for (int i = 0; i < kN; ++i) zd[i] = xd[i] + b;
}

sunrealtype WSqrSumLocal(N_Vector x, N_Vector w) {
  const double* xd = D(x);
  const double* wd = D(w);
  double sum = 0.0;
  for (int i = 0; i < kN; ++i) {
    const double p = xd[i] * wd[i];
    sum += p * p;
  }
  return sum;
}

sunrealtype WrmsNorm(N_Vector x, N_Vector w) { return std::sqrt(WSqrSumLocal(x, w) / kN); }

sunrealtype MaxNorm(N_Vector x) {
  const double* xd = D(x);
  double max = 0.0;
  for (int i = 0; i < kN; ++i) {
    if (std::fabs(xd[i]) > max) max = std::fabs(xd[i]);
  }
  return max;
}

sunrealtype Min(N_Vector x) {
  const double* xd = D(x);
  double min = xd[0];
  for (int i = 1; i < kN; ++i) {
    if (xd[i] < min) min = xd[i];
  }
  return min;
}

// ---------------------------------------------------------------------------------------
// Fused operations, computing what SUNDIALS' fallback through N_VScale and N_VLinearSum
// computes: z = c0 X0, then z <- c_i X_i + z in order of i (an axpy, since b = 1, z = y).

int LinearCombination(int nvec, sunrealtype* c, N_Vector* X, N_Vector z) {
  double* zd = D(z);
  bool aliased = false;  // z is one of X[1..]: later terms read the partial sum
  for (int j = 1; j < nvec; ++j) aliased = aliased || X[j] == z;
  if (aliased) {
    Scale(c[0], X[0], z);
    for (int j = 1; j < nvec; ++j) LinearSum(c[j], X[j], 1.0, z, z);
    return 0;
  }
  double acc[kN];
  const double* x0 = D(X[0]);
  for (int i = 0; i < kN; ++i) acc[i] = c[0] * x0[i];
  for (int j = 1; j < nvec; ++j) {
    const double* xj = D(X[j]);
    const double cj = c[j];
    for (int i = 0; i < kN; ++i) acc[i] += cj * xj[i];
  }
  for (int i = 0; i < kN; ++i) zd[i] = acc[i];
  return 0;
}

// Z_j = a_j x + Y_j (the fallback's N_VLinearSum(a_j, x, 1, Y_j, Z_j): every case of it
// with b = 1 rounds as a_j x + y).
int ScaleAddMulti(int nvec, sunrealtype* a, N_Vector x, N_Vector* Y, N_Vector* Z) {
  const double* xd = D(x);
  for (int j = 0; j < nvec; ++j) {
    const double* yd = D(Y[j]);
    double* zd = D(Z[j]);
    const double aj = a[j];
    for (int i = 0; i < kN; ++i) zd[i] = (aj * xd[i]) + yd[i];
  }
  return 0;
}

int ScaleVectorArray(int nvec, sunrealtype* c, N_Vector* X, N_Vector* Z) {
  for (int j = 0; j < nvec; ++j) Scale(c[j], X[j], Z[j]);
  return 0;
}

}  // namespace

N_Vector NewFixedVector(SUNContext ctx) {
  N_Vector v = N_VNew_Serial(kN, ctx);
  if (v == nullptr) return nullptr;
  N_Vector_Ops ops = v->ops;
  ops->nvlinearsum = LinearSum;
  ops->nvconst = Const;
  ops->nvprod = Prod;
  ops->nvdiv = Div;
  ops->nvscale = Scale;
  ops->nvabs = Abs;
  ops->nvinv = Inv;
  ops->nvaddconst = AddConst;
  ops->nvwrmsnorm = WrmsNorm;
  ops->nvwsqrsumlocal = WSqrSumLocal;
  ops->nvmaxnorm = MaxNorm;
  ops->nvmaxnormlocal = MaxNorm;
  ops->nvmin = Min;
  ops->nvminlocal = Min;
  ops->nvlinearcombination = LinearCombination;
  ops->nvscaleaddmulti = ScaleAddMulti;
  ops->nvscalevectorarray = ScaleVectorArray;
  Const(0.0, v);
  return v;
}

}  // namespace perch::sim
