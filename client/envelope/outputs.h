// The set of files an envelope is delivered as: DIR/envelope.{csv,json,svg,png} and
// envelope.csv-metadata.json. Shared by
// `perch run` and (for the distributed service) `perch envelope ID --out DIR`.
#pragma once

#include <string>
#include <vector>

#include "client/envelope/envelope.h"
#include "client/envelope/envelope_io.h"
#include "common/util/status.h"

namespace perch::envelope {

/// Creates `dir` if needed and writes the five files; the first failure is returned.
Status WriteEnvelopeOutputs(const std::string& dir, const Envelope& env, const Provenance& prov,
                            const perch::v1::SweepSpec& resolved,
                            const std::vector<MeasuredPoint>& measured);

/// mkdir -p.
Status MakeDirectories(const std::string& dir);

/// Whether a command may write its envelope into `dir`: yes if it does not exist, is empty,
/// or holds an earlier output of the same sweep (an envelope.json whose resolved sweep
/// equals `resolved`); otherwise only with `force`. The refusal says what `dir` holds and
/// how to go on (InvalidArgument: bad input, nothing written). `flag` names the option.
Status CheckOutputDirectory(const std::string& dir, const perch::v1::SweepSpec& resolved,
                            bool force, const std::string& flag = "--out");

/// Removes what an earlier output left in `dir` that a new one would not replace
/// (samples.csv unless `keep_samples`, envelope-measured.*, interrupted *.tmp / *.part).
void RemoveStaleOutputs(const std::string& dir, bool keep_samples);

}  // namespace perch::envelope
