#include "client/cli/service_adaptive.h"

#include <vector>

#include "client/cli/service_commands.h"
#include "client/envelope/adaptive_envelope.h"
#include "client/envelope/adaptive_sequence.h"
#include "service/client/adaptive_wire.h"
#include "worker/runner/refined_lattice.h"

namespace perch::cli {

envelope::AdaptiveProgress AdaptiveProgressOf(const perch::v1::SweepStatus& s) {
  const perch::v1::AdaptiveStatus& a = s.adaptive();
  envelope::AdaptiveProgress p;
  p.round = a.rounds();
  p.points = a.points();
  p.open_points = a.open_points();
  p.used = a.used() + a.round_done();
  p.budget = a.budget();
  p.round_done = a.round_done();
  p.round_total = a.round_total();
  p.elapsed_s = s.elapsed_s();
  return p;
}

StatusOr<envelope::Envelope> FetchAdaptiveEnvelope(service::ServiceClient* client,
                                                   const std::string& sweep_id,
                                                   perch::v1::SweepSpec* spec) {
  // A round that ends between two pages changes the points: read them all again (a round
  // takes far longer than reading its points, so a few tries do).
  for (int attempt = 0; attempt < 20; ++attempt) {
    std::vector<perch::v1::AdaptivePointState> points;
    perch::v1::AdaptiveStatus first_status;
    bool consistent = true;
    uint32_t total = 0;
    PERCH_RETURN_IF_ERROR(
        ForEachEnvelopePage(client, sweep_id, [&](const perch::v1::ClientReply& r, bool first) {
          if (first) {
            *spec = r.spec();
            total = r.total_cells();
            first_status = r.adaptive();
          } else if (r.adaptive().rounds() != first_status.rounds() || r.total_cells() != total) {
            consistent = false;
            return false;
          }
          for (const auto& p : r.points()) points.push_back(p);
          return true;
        }));
    if (!consistent) continue;
    if (!spec->has_adaptive()) {
      return Status::FailedPrecondition("sweep " + sweep_id + " is not adaptive");
    }
    auto layout = runner::SweepLayout::Build(*spec);
    if (!layout.ok()) return layout.status();
    const envelope::AdaptiveSettings settings = envelope::SettingsOf(*spec);
    const runner::RefinedLattice lattice(*layout, settings.depth);
    std::vector<envelope::AdaptivePoint> plan_points;
    plan_points.reserve(points.size());
    for (const auto& w : points) {
      auto p = service::AdaptivePointFromWire(w, *layout, lattice);
      if (!p.ok()) return p.status().WithContext("envelope of " + sweep_id);
      plan_points.push_back(std::move(*p));
    }
    if (plan_points.size() < layout->num_cells()) {
      return Status::FailedPrecondition("sweep " + sweep_id + ": the coordinator sent " +
                                        std::to_string(plan_points.size()) + " of its " +
                                        std::to_string(layout->num_cells()) + " grid points");
    }
    return envelope::BuildAdaptiveEnvelope(spec->name(), *layout, settings, plan_points,
                                           first_status.rounds(), first_status.used(),
                                           first_status.open_points() == 0);
  }
  return Status::Unavailable("sweep " + sweep_id +
                             ": its rounds kept ending while its points were read; try again");
}

}  // namespace perch::cli
