#include "worker/sim/fixed_nvector.h"

#include <immintrin.h>

#include <cmath>
#include <cstdlib>
#include <cstring>

namespace perch::sim {
namespace {

constexpr int kN = kFixedVectorLength;
// Elements stored (and processed by element-wise operations, in pairs): one of padding,
// which no reduction reads.
constexpr int kP = kFixedVectorStorage;

inline double* D(N_Vector v) { return NV_DATA_S(v); }

// Element-wise operations run on pairs of elements (GCC vector extension: SSE2 on x86-64,
// each lane the same IEEE operation as the scalar code; fp-contract is off for this file,
// see CMakeLists.txt, so no lane is ever fused into a multiply-add). Every pair is loaded
// before it is stored, so z may be one of the operands.
typedef double Pair __attribute__((vector_size(16)));
inline Pair Load(const double* p) {
  Pair r;
  std::memcpy(&r, p, sizeof r);
  return r;
}
inline Pair Splat(double c) { return Pair{c, c}; }
template <class F>
inline void Map(double* z, F f) {
  for (int i = 0; i < kP; i += 2) {
    const Pair r = f(i);
    std::memcpy(z + i, &r, sizeof r);
  }
}

// ---------------------------------------------------------------------------------------
// Standard operations, each as nvector_serial computes it (special cases included: they
// round differently, e.g. c (x + y) versus c x + c y).

void LinearSum(sunrealtype a, N_Vector x, sunrealtype b, N_Vector y, N_Vector z) {
  const double* xd = D(x);
  const double* yd = D(y);
  double* zd = D(z);
  const Pair A = Splat(a), B = Splat(b);
  if (b == 1.0 && z == y) {  // y <- a x + y
    if (a == 1.0) {
      Map(zd, [&](int i) { return Load(zd + i) + Load(xd + i); });
    } else if (a == -1.0) {
      Map(zd, [&](int i) { return Load(zd + i) - Load(xd + i); });
    } else {
      Map(zd, [&](int i) { return Load(zd + i) + A * Load(xd + i); });
    }
    return;
  }
  if (a == 1.0 && z == x) {  // x <- b y + x
    if (b == 1.0) {
      Map(zd, [&](int i) { return Load(zd + i) + Load(yd + i); });
    } else if (b == -1.0) {
      Map(zd, [&](int i) { return Load(zd + i) - Load(yd + i); });
    } else {
      Map(zd, [&](int i) { return Load(zd + i) + B * Load(yd + i); });
    }
    return;
  }
  if (a == 1.0 && b == 1.0) {
    Map(zd, [&](int i) { return Load(xd + i) + Load(yd + i); });
  } else if (a == 1.0 && b == -1.0) {
    Map(zd, [&](int i) { return Load(xd + i) - Load(yd + i); });
  } else if (a == -1.0 && b == 1.0) {
    Map(zd, [&](int i) { return Load(yd + i) - Load(xd + i); });
  } else if (a == 1.0) {  // z = b y + x
    Map(zd, [&](int i) { return (B * Load(yd + i)) + Load(xd + i); });
  } else if (b == 1.0) {  // z = a x + y
    Map(zd, [&](int i) { return (A * Load(xd + i)) + Load(yd + i); });
  } else if (a == -1.0) {  // z = b y - x
    Map(zd, [&](int i) { return (B * Load(yd + i)) - Load(xd + i); });
  } else if (b == -1.0) {  // z = a x - y
    Map(zd, [&](int i) { return (A * Load(xd + i)) - Load(yd + i); });
  } else if (a == b) {
    Map(zd, [&](int i) { return A * (Load(xd + i) + Load(yd + i)); });
  } else if (a == -b) {
    Map(zd, [&](int i) { return A * (Load(xd + i) - Load(yd + i)); });
  } else {
    Map(zd, [&](int i) { return (A * Load(xd + i)) + (B * Load(yd + i)); });
  }
}

void Const(sunrealtype c, N_Vector z) {
  Map(D(z), [&](int) { return Splat(c); });
}

void Prod(N_Vector x, N_Vector y, N_Vector z) {
  const double* xd = D(x);
  const double* yd = D(y);
  Map(D(z), [&](int i) { return Load(xd + i) * Load(yd + i); });
}

void Div(N_Vector x, N_Vector y, N_Vector z) {
  const double* xd = D(x);
  const double* yd = D(y);
  Map(D(z), [&](int i) { return Load(xd + i) / Load(yd + i); });
}

// c x for c = 1 and -1 is exact, as the serial vector's copy and negation are.
void Scale(sunrealtype c, N_Vector x, N_Vector z) {
  const double* xd = D(x);
  double* zd = D(z);
  if (c == 1.0) {
    if (z != x) Map(zd, [&](int i) { return Load(xd + i); });
  } else if (c == -1.0) {
    Map(zd, [&](int i) { return -Load(xd + i); });
  } else {
    const Pair C = Splat(c);
    Map(zd, [&](int i) { return C * Load(xd + i); });
  }
}

void Abs(N_Vector x, N_Vector z) {
  const double* xd = D(x);
  double* zd = D(z);
  for (int i = 0; i < kP; ++i) zd[i] = std::fabs(xd[i]);
}

void Inv(N_Vector x, N_Vector z) {
  const double* xd = D(x);
  Map(D(z), [&](int i) { return Splat(1.0) / Load(xd + i); });
}

void AddConst(N_Vector x, sunrealtype b, N_Vector z) {
  const double* xd = D(x);
  const Pair B = Splat(b);
  Map(D(z), [&](int i) { return Load(xd + i) + B; });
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
  static_assert(kP == 8);
  const double* x0 = D(X[0]);  // X[0] == z reads z before it is written, as N_VScale does
  const Pair c0 = Splat(c[0]);
  Pair a0 = c0 * Load(x0), a1 = c0 * Load(x0 + 2), a2 = c0 * Load(x0 + 4), a3 = c0 * Load(x0 + 6);
  for (int j = 1; j < nvec; ++j) {
    const Pair cj = Splat(c[j]);
    if (X[j] == z) {
      // The fallback's z <- c_j z + z reads the partial sum, which is a0..a3.
      a0 += cj * a0;
      a1 += cj * a1;
      a2 += cj * a2;
      a3 += cj * a3;
      continue;
    }
    const double* xj = D(X[j]);
    a0 += cj * Load(xj);
    a1 += cj * Load(xj + 2);
    a2 += cj * Load(xj + 4);
    a3 += cj * Load(xj + 6);
  }
  double* zd = D(z);
  std::memcpy(zd, &a0, sizeof a0);
  std::memcpy(zd + 2, &a1, sizeof a1);
  std::memcpy(zd + 4, &a2, sizeof a2);
  std::memcpy(zd + 6, &a3, sizeof a3);
  return 0;
}

// The same with 4-element AVX lanes (two per vector instead of four SSE2 pairs), chosen at
// run time when the CPU has AVX: each lane performs the same IEEE multiply and add in the
// same order (fp-contract is off for this file, and the target adds no FMA), so the bits
// are those of LinearCombination() above; half the instructions on the hottest vector
// operation (every stage, solution, error estimate and dense-output evaluation).
// Each 4-element lane is loaded as two 16-byte halves: the right-hand side stores its
// output in 16-byte pairs, and a 32-byte load of two 16-byte stores still in the store
// buffer cannot be forwarded (it waits for both to reach the cache).
typedef double Quad __attribute__((vector_size(32)));
__attribute__((target("avx"))) inline Quad LoadQuad(const double* p) {
  return Quad(
      _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(p)), _mm_loadu_pd(p + 2), 1));
}
__attribute__((target("avx"))) int LinearCombinationAvx(int nvec, sunrealtype* c, N_Vector* X,
                                                        N_Vector z) {
  static_assert(kP == 8);
  const double* x0 = D(X[0]);
  const double c0s = c[0];
  const Quad c0 = Quad{c0s, c0s, c0s, c0s};
  Quad a0 = c0 * LoadQuad(x0), a1 = c0 * LoadQuad(x0 + 4);
  for (int j = 1; j < nvec; ++j) {
    const double cjs = c[j];
    const Quad cj = Quad{cjs, cjs, cjs, cjs};
    if (X[j] == z) {  // the partial sum, as in LinearCombination()
      a0 += cj * a0;
      a1 += cj * a1;
      continue;
    }
    const double* xj = D(X[j]);
    a0 += cj * LoadQuad(xj);
    a1 += cj * LoadQuad(xj + 4);
  }
  double* zd = D(z);
  std::memcpy(zd, &a0, sizeof a0);
  std::memcpy(zd + 4, &a1, sizeof a1);
  return 0;
}

// Z_j = a_j x + Y_j (the fallback's N_VLinearSum(a_j, x, 1, Y_j, Z_j): every case of it
// with b = 1 rounds as a_j x + y).
int ScaleAddMulti(int nvec, sunrealtype* a, N_Vector x, N_Vector* Y, N_Vector* Z) {
  const double* xd = D(x);
  for (int j = 0; j < nvec; ++j) {
    const double* yd = D(Y[j]);
    const Pair A = Splat(a[j]);
    Map(D(Z[j]), [&](int i) { return (A * Load(xd + i)) + Load(yd + i); });
  }
  return 0;
}

int ScaleVectorArray(int nvec, sunrealtype* c, N_Vector* X, N_Vector* Z) {
  for (int j = 0; j < nvec; ++j) Scale(c[j], X[j], Z[j]);
  return 0;
}

// Gives an empty serial vector its own storage of kP elements (zero).
N_Vector WithStorage(N_Vector v) {
  if (v == nullptr) return nullptr;
  auto* data = static_cast<double*>(std::malloc(kP * sizeof(double)));
  if (data == nullptr) {
    N_VDestroy_Serial(v);
    return nullptr;
  }
  for (int i = 0; i < kP; ++i) data[i] = 0.0;
  NV_OWN_DATA_S(v) = SUNTRUE;  // N_VDestroy_Serial frees it
  NV_DATA_S(v) = data;
  return v;
}

N_Vector Clone(N_Vector w) { return WithStorage(N_VCloneEmpty_Serial(w)); }

}  // namespace

N_Vector NewFixedVector(SUNContext ctx, bool avx) {
  N_Vector v = N_VNewEmpty_Serial(kN, ctx);
  if (v == nullptr) return nullptr;
  N_Vector_Ops ops = v->ops;
  // Clones get the padded storage too; vectors without it (empty clones, foreign arrays)
  // would be read past their end, so those operations are not offered.
  ops->nvclone = Clone;
  ops->nvcloneempty = nullptr;
  ops->nvsetarraypointer = nullptr;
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
  ops->nvlinearcombination =
      avx && __builtin_cpu_supports("avx") ? LinearCombinationAvx : LinearCombination;
  ops->nvscaleaddmulti = ScaleAddMulti;
  ops->nvscalevectorarray = ScaleVectorArray;
  return WithStorage(v);
}

}  // namespace perch::sim
