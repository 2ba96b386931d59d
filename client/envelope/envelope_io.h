// Writing and reading envelopes: envelope.csv (tidy, one row per cell, a header and nothing
// else: pandas.read_csv(path) as is), its CSVW metadata sidecar envelope.csv-metadata.json
// (format version, column units and meanings, provenance) and envelope.json (the same plus
// the full resolved sweep spec). Formats: client/envelope/ENVELOPE_FORMAT.md. Output is a pure
// function of the envelope and provenance, so equal envelopes give byte-identical files.
#pragma once

#include <nlohmann/json.hpp>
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

/// The version of envelope.csv's columns, in its sidecar's "dc:conformsTo".
inline constexpr const char* kEnvelopeCsvFormat = "perch.envelope.csv.v2";
/// The same for adaptive sweeps: v2's columns, then depth, interval_lo/hi, looks, stop and a
/// verdict column per level; refined points are rows after the grid cells.
inline constexpr const char* kAdaptiveEnvelopeCsvFormat = "perch.envelope-adaptive.csv.v1";

/// envelope.csv's content: a header and one row per cell; empty fields for missing values.
std::string EnvelopeCsvText(const Envelope& env);
/// Writes EnvelopeCsvText(env) to `path` (atomically).
Status WriteEnvelopeCsv(const Envelope& env, const Provenance& prov, const std::string& path);
/// The W3C CSVW metadata of the CSV called `csv_name` (beside it): format version, every
/// column's datatype, unit and meaning, and the provenance.
/// `env` (optional) adds an adaptive envelope's columns and settings.
Status WriteEnvelopeCsvMetadata(const Provenance& prov, const std::string& csv_name,
                                const std::string& path, const Envelope* env = nullptr);
Status WriteEnvelopeJson(const Envelope& env, const Provenance& prov,
                         const perch::v1::SweepSpec& resolved, const std::string& path);

/// One panel as envelope.json writes it in "panels".
nlohmann::ordered_json PanelJson(const Panel& p);
/// One cell as envelope.json writes it in "cells" and adaptive.refined (panel, vn_index,
/// ..., means; an adaptive sweep's points add cell, depth, interval, looks, stop, verdicts).
nlohmann::ordered_json CellJson(const CellStats& c);

/// Reads envelope.json (written by WriteEnvelopeJson); `spec` and `prov` are optional.
StatusOr<Envelope> ReadEnvelopeJson(const std::string& path, Provenance* prov = nullptr,
                                    perch::v1::SweepSpec* spec = nullptr);

}  // namespace perch::envelope
