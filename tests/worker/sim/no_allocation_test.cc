// A trajectory allocates nothing on the heap once the Simulator exists (the issue's
// requirement: CVODE/ARKODE memory is reused across trajectories). Counts calls to
// malloc/calloc/realloc by interposing them in this executable (glibc's __libc_* do the
// work), so allocations inside SUNDIALS are counted too.
#include <gtest/gtest.h>

#include <atomic>
#include <cstddef>

#include "client/cli/model_loading.h"
#include "worker/model/compiled_model.h"
#include "worker/model/paper_parameters.h"
#include "worker/sim/simulator.h"

extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
}

namespace {
std::atomic<long> g_allocations{0};
std::atomic<bool> g_counting{false};
}  // namespace

extern "C" void* malloc(size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
  return __libc_malloc(n);
}
extern "C" void* calloc(size_t n, size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
  return __libc_calloc(n, size);
}
extern "C" void* realloc(void* p, size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
  return __libc_realloc(p, n);
}

namespace perch::sim {
namespace {

long AllocationsDuring(Simulator& s, const model::CompiledModel& m, const Scenario& sc) {
  g_allocations = 0;
  g_counting = true;
  const Result r = s.Run(m, sc);
  g_counting = false;
  EXPECT_NE(r.outcome, Outcome::kSolverError) << r.message;
  return g_allocations.load();
}

TEST(NoAllocationTest, InterpositionWorks) {
  g_allocations = 0;
  g_counting = true;
  void* p = std::malloc(64);
  g_counting = false;
  std::free(p);
  EXPECT_EQ(g_allocations.load(), 1);
}

TEST(NoAllocationTest, TrajectoriesAllocateNothingAfterSetUp) {
  for (const char* method : {"erk_dp", "adams", "bdf"}) {
    auto spec = cli::LoadModel(
        {"", "", {std::string("solver.method=") + method, "effects.pad_slip.enabled=true"}});
    ASSERT_TRUE(spec.ok());
    const model::CompiledModel m = model::Compile(*spec);
    Simulator s;
    s.Run(m, {90, 1.4, 0.3, 0, 0});  // set-up: creates the integrator and root arrays
    for (const Scenario& sc : {Scenario{90, 1.4, 0.3, 0, 0}, Scenario{90, 2.8, 0.3, 0, 0},
                               Scenario{90, 0.5, 0.0, 0, 0}, Scenario{90, 0.5, 1.0, 0, 0},
                               Scenario{180, 1.2, 0.2, 20, 30}, Scenario{90, 0.9, 0.8, 0, 0}}) {
      EXPECT_EQ(AllocationsDuring(s, m, sc), 0)
          << method << " at v_n " << sc.normal_velocity << ", v_t " << sc.tangential_velocity;
    }
  }
}

}  // namespace
}  // namespace perch::sim
