// Developer tool: prints every bit of the Result of many trajectories, so that a change to
// the integrator can be checked to leave results bit-identical (diff two builds' output).
//   perch-digest [--brief] [--only CASE] > digest.txt
// Cases: the 40 x 25 vertical grid (v_n 0.2..3.5, v_t 0..1.2 m/s) for the default model, the
// inverted and floor surfaces, a 20 deg pitch, the microspine gripper, no foam, a damped
// rebound spring, every library effect at its typical value, and the Adams and BDF methods.
// Each line: case, v_n, v_t, outcome, message, and every figure as a hexadecimal double.
// --brief prints one FNV-1a hash per case instead; --only runs one case (for profiling:
// `valgrind --tool=callgrind --toggle-collect='perch::sim::Simulator::Run*' perch-digest
// --brief --only vertical` counts the instructions of the 1000 trajectories alone).
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "client/cli/model_loading.h"
#include "common/util/fnv.h"
#include "worker/model/compiled_model.h"
#include "worker/sim/simulator.h"

namespace {

struct Case {
  const char* name;
  std::vector<std::string> sets;
  double surface = 90;
  double pitch = 0;
  const char* gripper = "";
  int stride = 1;  // every stride-th grid point (the slow methods)
};

uint64_t Fnv(uint64_t h, const void* p, size_t n) { return perch::Fnv1a64(h, p, n); }

}  // namespace

int main(int argc, char** argv) {
  bool brief = false;
  std::string only;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--brief") == 0) {
      brief = true;
    } else if (std::strcmp(argv[i], "--only") == 0 && i + 1 < argc) {
      only = argv[++i];
    } else {
      std::fprintf(stderr, "usage: perch-digest [--brief] [--only CASE]\n");
      return 2;
    }
  }
  const std::vector<Case> cases = {
      {"vertical", {}},
      {"inverted", {}, 180},
      {"floor", {}, 0},
      {"pitch20", {}, 90, 20},
      {"pitch-15", {}, 90, -15},
      {"microspine", {}, 90, 0, "microspine"},
      {"no_foam", {"foam.enabled=false"}},
      {"damped_rebound", {"rebound.damping=0.5"}},
      {"soft_rebound", {"rebound.stiffness=25", "foam.normal_damping=0"}},
      {"pad_slip", {"effects.pad_slip.enabled=true"}},
      {"latch_bounce", {"effects.latch_bounce.enabled=true"}},
      {"truss_friction", {"effects.truss_friction.enabled=true"}},
      {"hunt_crossley", {"effects.hunt_crossley.enabled=true"}},
      {"limit_scale", {"effects.limit_scale.enabled=true"}},
      {"peel_moment", {"effects.peel_moment.enabled=true"}, 90, 10},
      {"rotor_thrust", {"effects.rotor_thrust.enabled=true"}},
      {"sensor_mount", {"effects.sensor_mount.enabled=true"}},
      {"two_effects", {"effects.pad_slip.enabled=true", "effects.limit_scale.enabled=true"}},
      {"rtol1e-7", {"solver.rtol=1e-7"}},
      {"adams", {"solver.method=adams"}, 90, 0, "", 3},
      {"bdf", {"solver.method=bdf"}, 90, 0, "", 7},
  };
  perch::sim::Simulator sim;
  for (const Case& c : cases) {
    if (!only.empty() && only != c.name) continue;
    perch::cli::ModelSource src;
    src.sets = c.sets;
    src.gripper = c.gripper;
    auto spec = perch::cli::LoadModel(src);
    if (!spec.ok()) {
      std::fprintf(stderr, "%s: %s\n", c.name, spec.status().message().c_str());
      return 2;
    }
    const perch::model::CompiledModel m = perch::model::Compile(*spec);
    uint64_t h = 1469598103934665603ull;
    int k = 0;
    for (int j = 0; j < 25; ++j) {
      for (int i = 0; i < 40; ++i, ++k) {
        if (k % c.stride != 0) continue;
        const double vn = 0.2 + 3.3 * i / 39.0, vt = 1.2 * j / 24.0;
        const perch::sim::Result r = sim.Run(m, {c.surface, vn, vt, c.pitch, 0});
        const perch::sim::Figures& f = r.figures;
        const double v[] = {f.touchdown_time,    f.latch_time,        f.end_time,
                            f.latch_speed,       f.engagement_energy, f.peak_rebound_force,
                            f.max_load_fraction, f.limit_margin,      f.max_foam_compression,
                            f.restitution,       f.wall_restitution};
        const long counts[] = {f.steps, f.rhs_evals, f.root_evals, f.events};
        if (brief) {
          const int o = static_cast<int>(r.outcome);
          h = Fnv(h, &o, sizeof o);
          h = Fnv(h, r.message, std::strlen(r.message));
          h = Fnv(h, v, sizeof v);
          continue;
        }
        std::printf("%s %.4f %.4f %s \"%s\"", c.name, vn, vt,
                    std::string(perch::sim::OutcomeName(r.outcome)).c_str(), r.message);
        for (double x : v) std::printf(" %a", x);
        for (long x : counts) std::printf(" %ld", x);
        std::printf("\n");
      }
    }
    if (brief) std::printf("%-16s %016" PRIx64 "\n", c.name, h);
  }
  return 0;
}
