// The fixed-length vector computes every operation with the bits of SUNDIALS' serial
// vector (nvector_serial, fused operations off: the fallback through N_VScale and
// N_VLinearSum that the serial vector runs by default), for the coefficient special cases
// the serial code branches on and for every aliasing SUNDIALS may use.
#include "worker/sim/fixed_nvector.h"

#include <gtest/gtest.h>
#include <sundials/sundials_nvector.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

namespace perch::sim {
namespace {

constexpr int kN = kFixedVectorLength;

class FixedNVectorTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_EQ(SUNContext_Create(nullptr, &ctx_), 0); }
  void TearDown() override {
    for (N_Vector v : made_) N_VDestroy(v);
    SUNContext_Free(&ctx_);
  }
  // A fixed vector and a serial vector holding the same random values (with a zero, a
  // negative zero and values of both signs among them).
  void Pair(N_Vector* fixed, N_Vector* serial) {
    *fixed = NewFixedVector(ctx_, avx_);
    *serial = N_VNew_Serial(kN, ctx_);
    ASSERT_NE(*fixed, nullptr);
    ASSERT_NE(*serial, nullptr);
    made_.push_back(*fixed);
    made_.push_back(*serial);
    std::uniform_real_distribution<double> u(-3, 3);
    for (int i = 0; i < kN; ++i) {
      const double x = i == 2 ? 0.0 : i == 5 ? -0.0 : u(rng_) * std::pow(10.0, u(rng_));
      N_Vector f = *fixed, s = *serial;
      FixedData(f)[i] = NV_DATA_S(s)[i] = x;
    }
  }
  bool avx_ = true;  // NewFixedVector's AVX linear combination (where the CPU has it)
  static void ExpectSameBits(N_Vector fixed, N_Vector serial, const char* what) {
    EXPECT_EQ(std::memcmp(FixedData(fixed), NV_DATA_S(serial), kN * sizeof(double)), 0) << what;
  }

  SUNContext ctx_ = nullptr;
  std::mt19937_64 rng_{12345};
  std::vector<N_Vector> made_;
};

const double kCoefficients[] = {1.0, -1.0, 0.0, 2.5, -0.37, 1e-7};

TEST_F(FixedNVectorTest, LinearSumMatchesSerialInEveryCaseAndAliasing) {
  for (double a : kCoefficients) {
    for (double b : kCoefficients) {
      for (int alias = 0; alias < 3; ++alias) {  // z separate, z == x, z == y
        N_Vector fx, sx, fy, sy, fz, sz;
        Pair(&fx, &sx);
        Pair(&fy, &sy);
        Pair(&fz, &sz);
        N_Vector fo = alias == 1 ? fx : alias == 2 ? fy : fz;
        N_Vector so = alias == 1 ? sx : alias == 2 ? sy : sz;
        N_VLinearSum(a, fx, b, fy, fo);
        N_VLinearSum(a, sx, b, sy, so);
        ExpectSameBits(fo, so, "linear sum");
      }
    }
  }
}

TEST_F(FixedNVectorTest, ElementwiseOperationsAndNormsMatchSerial) {
  N_Vector fx, sx, fy, sy, fz, sz;
  Pair(&fx, &sx);
  Pair(&fy, &sy);
  Pair(&fz, &sz);
  for (double c : kCoefficients) {
    N_VScale(c, fx, fz);
    N_VScale(c, sx, sz);
    ExpectSameBits(fz, sz, "scale");
    N_VScale(c, fz, fz);  // in place
    N_VScale(c, sz, sz);
    ExpectSameBits(fz, sz, "scale in place");
    N_VAddConst(fx, c, fz);
    N_VAddConst(sx, c, sz);
    ExpectSameBits(fz, sz, "add const");
  }
  N_VAbs(fx, fz);
  N_VAbs(sx, sz);
  ExpectSameBits(fz, sz, "abs");
  N_VProd(fx, fy, fz);
  N_VProd(sx, sy, sz);
  ExpectSameBits(fz, sz, "prod");
  N_VDiv(fx, fy, fz);
  N_VDiv(sx, sy, sz);
  ExpectSameBits(fz, sz, "div");
  N_VAbs(fy, fy);
  N_VAbs(sy, sy);
  N_VAddConst(fy, 0.5, fy);
  N_VAddConst(sy, 0.5, sy);
  N_VInv(fy, fz);
  N_VInv(sy, sz);
  ExpectSameBits(fz, sz, "inv");
  const double fw = N_VWrmsNorm(fx, fy), sw = N_VWrmsNorm(sx, sy);
  EXPECT_EQ(std::memcmp(&fw, &sw, sizeof fw), 0) << fw << " vs " << sw;
  EXPECT_EQ(N_VMaxNorm(fx), N_VMaxNorm(sx));
  EXPECT_EQ(N_VMin(fx), N_VMin(sx));
  N_VConst(-0.25, fz);
  N_VConst(-0.25, sz);
  ExpectSameBits(fz, sz, "const");
}

TEST_F(FixedNVectorTest, FusedOperationsMatchTheSerialFallback) {
  // As ERKStep uses them: up to 8 terms, coefficients including 0 and +-1, and z among
  // the terms (X[0] and later ones). The linear combination both with AVX (where the CPU
  // has it, as the simulator runs it) and with SSE2 pairs.
  for (int nvec = 1; nvec <= 8; ++nvec) {
    for (bool avx : {true, false}) {
      avx_ = avx;
      for (int alias = -1; alias < nvec; ++alias) {
        std::vector<N_Vector> fX(nvec), sX(nvec);
        std::vector<double> c(nvec);
        for (int j = 0; j < nvec; ++j) {
          Pair(&fX[j], &sX[j]);
          c[j] = kCoefficients[(j * 5 + nvec) % 6];
        }
        N_Vector fz, sz;
        Pair(&fz, &sz);
        if (alias >= 0) {
          fz = fX[alias];
          sz = sX[alias];
        }
        N_VLinearCombination(nvec, c.data(), fX.data(), fz);
        N_VLinearCombination(nvec, c.data(), sX.data(), sz);
        ExpectSameBits(fz, sz, avx ? "linear combination (avx)" : "linear combination (sse2)");
      }
    }
    avx_ = true;
    std::vector<N_Vector> fY(nvec), sY(nvec), fZ(nvec), sZ(nvec);
    std::vector<double> a(nvec);
    N_Vector fx, sx;
    Pair(&fx, &sx);
    for (int j = 0; j < nvec; ++j) {
      Pair(&fY[j], &sY[j]);
      Pair(&fZ[j], &sZ[j]);
      a[j] = kCoefficients[(j + nvec) % 6];
      if (j % 2 == 1) {  // Z == Y, as CVODE does
        fZ[j] = fY[j];
        sZ[j] = sY[j];
      }
    }
    N_VScaleAddMulti(nvec, a.data(), fx, fY.data(), fZ.data());
    N_VScaleAddMulti(nvec, a.data(), sx, sY.data(), sZ.data());
    for (int j = 0; j < nvec; ++j) ExpectSameBits(fZ[j], sZ[j], "scale add multi");
    N_VScaleVectorArray(nvec, a.data(), fY.data(), fZ.data());
    N_VScaleVectorArray(nvec, a.data(), sY.data(), sZ.data());
    for (int j = 0; j < nvec; ++j) ExpectSameBits(fZ[j], sZ[j], "scale vector array");
  }
}

TEST_F(FixedNVectorTest, ClonesArePaddedFixedVectorsAndIsSerialToSolvers) {
  N_Vector f, s;
  Pair(&f, &s);
  N_Vector c = N_VClone(f);
  ASSERT_NE(c, nullptr);
  made_.push_back(c);
  EXPECT_EQ(N_VGetVectorID(c), SUNDIALS_NVEC_SERIAL);  // CVODE's dense solver needs it
  EXPECT_EQ(N_VGetLength(c), kN);
  EXPECT_EQ(c->ops->nvlinearcombination, f->ops->nvlinearcombination);
  EXPECT_EQ(c->ops->nvcloneempty, nullptr);  // no unpadded storage can be attached
  EXPECT_EQ(c->ops->nvsetarraypointer, nullptr);
  for (int i = 0; i < kFixedVectorStorage; ++i) EXPECT_EQ(FixedData(c)[i], 0.0);
  N_VScale(2.0, f, c);
  N_VScale(2.0, s, s);
  ExpectSameBits(c, s, "scale into a clone");
}

}  // namespace
}  // namespace perch::sim
