#include "service/coordinator/metrics.h"

#include <sstream>

namespace perch::service {
namespace {

void Metric(std::ostringstream& out, const char* name, const char* type, const char* help,
            double value) {
  out << "# HELP " << name << " " << help << "\n# TYPE " << name << " " << type << "\n"
      << name << " " << value << "\n";
}

}  // namespace

std::string FormatPrometheus(const CoordinatorMetrics& m) {
  std::ostringstream out;
  out.precision(12);
  Metric(out, "perch_up", "gauge", "1 while the coordinator runs.", 1);
  Metric(out, "perch_epoch", "gauge", "Coordinator epoch (increases at every start).",
         static_cast<double>(m.epoch));
  Metric(out, "perch_store_ok", "gauge", "1 when the database can be written.", m.store_ok ? 1 : 0);
  Metric(out, "perch_queue_depth", "gauge", "Jobs waiting to be assigned.",
         static_cast<double>(m.queue_depth));
  Metric(out, "perch_jobs_in_flight", "gauge", "Jobs assigned and not yet returned.",
         static_cast<double>(m.jobs_in_flight));
  Metric(out, "perch_workers_alive", "gauge", "Workers heard from within their lease.",
         static_cast<double>(m.workers_alive));
  Metric(out, "perch_jobs_per_second", "gauge", "Jobs completed per second (last second).",
         m.jobs_per_second);
  Metric(out, "perch_jobs_assigned_total", "counter", "Job attempts issued.",
         static_cast<double>(m.jobs_assigned));
  Metric(out, "perch_jobs_completed_total", "counter", "Job results stored.",
         static_cast<double>(m.jobs_completed));
  Metric(out, "perch_trajectories_completed_total", "counter", "Trajectories stored.",
         static_cast<double>(m.trajectories_completed));
  Metric(out, "perch_jobs_reissued_total", "counter",
         "Jobs issued again after a worker was lost, hung or unreachable.",
         static_cast<double>(m.jobs_reissued));
  Metric(out, "perch_results_duplicate_total", "counter",
         "Results that arrived for jobs already stored (not counted twice).",
         static_cast<double>(m.results_duplicate));
  Metric(out, "perch_requests_total", "counter", "Client requests handled.",
         static_cast<double>(m.requests));
  Metric(out, "perch_sweeps_submitted_total", "counter", "Sweeps accepted.",
         static_cast<double>(m.sweeps_submitted));
  Metric(out, "perch_store_errors_total", "counter", "Database operations that failed.",
         static_cast<double>(m.store_errors));
  Metric(out, "perch_dds_incompatible_qos_total", "counter",
         "Writers a reader could not match because of incompatible QoS.",
         static_cast<double>(m.dds_incompatible_qos));
  out << "# HELP perch_rejected_messages_total Messages dropped, by reason.\n"
      << "# TYPE perch_rejected_messages_total counter\n";
  uint64_t total = 0;
  for (const auto& [reason, n] : m.rejected) {
    out << "perch_rejected_messages_total{reason=\"" << reason << "\"} " << n << "\n";
    total += n;
  }
  out << "perch_rejected_messages_total{reason=\"all\"} " << total << "\n";
  return out.str();
}

}  // namespace perch::service
