// Writing and reading envelopes: envelope.csv (tidy, one row per cell, provenance in '#'
// lines; pandas.read_csv(path, comment='#')) and envelope.json (the same plus the full
// resolved sweep spec). Formats: client/envelope/ENVELOPE_FORMAT.md. Output is a pure
// function of the envelope and provenance, so equal envelopes give byte-identical files.
#pragma once

#include <string>

#include "client/envelope/envelope.h"
#include "common/util/status.h"
#include "perch/v1/sweep.pb.h"

namespace perch::envelope {

struct Provenance {
  std::string sweep_name;
  std::string perch_version;
  std::string git_commit;
  std::string sundials;
  std::string model_hash;  // FNV-1a 64 of the deterministic serialisation of all models
  std::string solver;      // method and tolerances
  uint64_t seed = 0;
  uint32_t samples_per_cell = 0;
  bool complete = false;
};

/// Provenance of `resolved` as run by this binary.
Provenance MakeProvenance(const perch::v1::SweepSpec& resolved, bool complete);

/// Hex FNV-1a 64 of the models of all configurations (deterministic serialisation).
std::string ModelHash(const perch::v1::SweepSpec& resolved);

Status WriteEnvelopeCsv(const Envelope& env, const Provenance& prov, const std::string& path);
Status WriteEnvelopeJson(const Envelope& env, const Provenance& prov,
                         const perch::v1::SweepSpec& resolved, const std::string& path);

/// Reads envelope.json (written by WriteEnvelopeJson); `spec` and `prov` are optional.
StatusOr<Envelope> ReadEnvelopeJson(const std::string& path, Provenance* prov = nullptr,
                                    perch::v1::SweepSpec* spec = nullptr);

}  // namespace perch::envelope
