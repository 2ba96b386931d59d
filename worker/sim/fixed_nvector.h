// A SUNDIALS N_Vector for the simulator's 7-element state whose operations are compiled
// for that fixed length.
//
// Why. SUNDIALS reaches every vector operation through a function pointer, and the serial
// vector (nvector_serial) loops over a run-time length; with fused operations off (its
// default) N_VLinearCombination, which ERKStep uses for every stage, the solution, the
// error estimate and the dense output, falls back to one N_VScale plus one N_VLinearSum
// per term. For 7 elements that generic machinery costs more than the arithmetic: it was a
// third of the instructions of a trajectory (worker/sim/INTEGRATION.md, "Profile").
//
// What. The vector *is* a serial vector (same content, same ID, so CVODE's dense linear
// solver and every operation not overridden keep working), with the hot operations
// replaced by fixed-length versions, fused ones (linear combination, scale-add-multi,
// scale of a vector array) included. Its storage has one element of padding, so
// element-wise operations run on pairs of elements; clones get the same storage, and
// the operations that would attach foreign (unpadded) storage, N_VCloneEmpty and
// N_VSetArrayPointer, are not offered.
//
// Bits. Every operation computes each element with the same IEEE operations in the same
// order as nvector_serial does (for the fused ones: as SUNDIALS' fallback through
// N_VScale and N_VLinearSum does, which is what the serial vector runs with fused
// operations off), so trajectories are bit-identical to those with the serial vector.
// Element-wise loops may be vectorised (each lane is the same scalar operation);
// reductions are summed in index order.
#pragma once

#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>

namespace perch::sim {

/// Length of the vectors NewFixedVector() makes.
inline constexpr int kFixedVectorLength = 7;
/// Elements they store: one more, never read by a reduction, so that element-wise
/// operations work on pairs (SSE2) without a scalar tail.
inline constexpr int kFixedVectorStorage = 8;

/// A new vector of kFixedVectorLength elements (zero), or nullptr if allocation fails.
/// Destroy with N_VDestroy(). `avx`: use the AVX linear combination when the CPU has AVX
/// (the same bits as the SSE2 one; false only to test the SSE2 one on such a CPU).
N_Vector NewFixedVector(SUNContext ctx, bool avx = true);

/// The element array of a vector made by NewFixedVector() (or a clone of it), without the
/// call through the operations table N_VGetArrayPointer() makes.
inline double* FixedData(N_Vector v) { return NV_DATA_S(v); }

}  // namespace perch::sim
