// What the REST API and dashboard (service/api/rest_api.h) read and change, as an interface:
// the coordinator implements it over its own loop and database (coordinator_source.h),
// `perch serve DIR...` over envelope directories written by `perch run`
// (directory_source.h), so both serve the same page and the same endpoints.
//
// Thread-safety: every method may be called from any HTTP thread at once.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "client/envelope/envelope.h"
#include "client/envelope/envelope_io.h"
#include "common/util/status.h"
#include "perch/v1/service.pb.h"
#include "perch/v1/sweep.pb.h"

namespace perch::api {

/// One sweep with its whole envelope as of one moment (partial while it runs).
struct SweepView {
  perch::v1::SweepStatus status;
  perch::v1::SweepSpec spec;    // resolved
  envelope::Envelope envelope;  // every cell (n = 0 where nothing ran yet)
  envelope::Provenance provenance;
  uint64_t cursor = 0;  // change-feed position the envelope is as of
};

/// Cells that changed after a change-feed position, with their totals now.
struct ChangeSet {
  uint64_t cursor = 0;  // resume here: nothing stored up to it is left out
  std::vector<std::pair<uint32_t, envelope::CellStats>> cells;  // (cell index, statistics)
  bool more = false;  // the batch was cut; ask again from `cursor` at once
};

class ApiSource {
 public:
  virtual ~ApiSource() = default;

  /// True for `perch serve`: submits and cancels are refused (405).
  virtual bool read_only() const = 0;
  /// "coordinator" or "directories" (shown by the dashboard).
  virtual std::string kind() const = 0;

  /// Every sweep with its status, in submit order.
  virtual StatusOr<std::vector<perch::v1::SweepStatus>> ListSweeps() = 0;
  /// One sweep's status (NotFound for an unknown id).
  virtual StatusOr<perch::v1::SweepStatus> GetStatus(const std::string& id) = 0;
  /// One sweep with its spec and envelope (NotFound for an unknown id).
  virtual StatusOr<SweepView> GetSweep(const std::string& id) = 0;
  /// The bytes of envelope.csv, envelope.csv-metadata.json, envelope.json, envelope.svg or
  /// envelope.png: the same bytes `perch envelope ID --out DIR` (or `perch run`) writes.
  virtual StatusOr<std::string> EnvelopeFile(const std::string& id, const std::string& name) = 0;
  /// Workers alive now (none for directories).
  virtual StatusOr<std::vector<perch::v1::WorkerInfo>> Workers() = 0;

  /// Submits a sweep file's text (YAML or JSON, as `perch submit FILE` reads it; `name`
  /// stands for the file in error messages). InvalidArgument with the file:line message
  /// for a bad sweep, Unavailable when the database cannot be written.
  virtual StatusOr<std::string> Submit(const std::string& text, const std::string& name,
                                       const std::string& submitter) = 0;
  /// Cancels a sweep (its results so far are kept); returns its status after.
  virtual StatusOr<perch::v1::SweepStatus> Cancel(const std::string& id) = 0;

  /// Cells of sweep `id` changed after change-feed position `after` (0: every cell that
  /// has results). Positions only grow; a reconnecting client gives its last one.
  virtual StatusOr<ChangeSet> Changes(const std::string& id, uint64_t after) = 0;
  /// Blocks until something may have changed after generation `seen` (a result stored, a
  /// sweep state changed) or `timeout_ms` passed; returns the current generation.
  virtual uint64_t WaitForChange(uint64_t seen, int timeout_ms) = 0;
};

}  // namespace perch::api
