// Large envelopes (more than LargeEnvelopeCells() cells, 20,000 by default): the forms
// their files take so that they stay small enough to open and are written with bounded
// memory (client/envelope/ENVELOPE_FORMAT.md, "Large envelopes"):
//   envelope.json  a summary (format perch.envelope-summary.v1): provenance, the sweep,
//                  the panels and per-panel counts, and where the cells are: envelope.csv,
//                  whose rows (one per cell, in cell order) are the per-cell data;
//   envelope.svg   the cells as one embedded raster image per panel (client/plot).
// Adaptive envelopes keep the inline form (their size is bounded by their budget).
//
// The threshold can be lowered (tests: a small sweep takes the large path) with the
// environment variable PERCH_LARGE_ENVELOPE_CELLS.
#pragma once

#include <cstddef>
#include <string>

#include "client/envelope/envelope.h"
#include "common/util/status.h"

namespace perch::envelope {

/// envelope.json with the cells inline (every envelope up to the threshold).
inline constexpr const char* kEnvelopeJsonFormat = "perch.envelope.v1";
/// envelope.json of a large envelope: a summary, cells in envelope.csv.
inline constexpr const char* kEnvelopeSummaryFormat = "perch.envelope-summary.v1";
/// Default threshold: envelope.json about 12 MB, the vector SVG about 10 MB at it.
inline constexpr size_t kDefaultLargeEnvelopeCells = 20000;

/// The threshold: $PERCH_LARGE_ENVELOPE_CELLS if set to a whole number, else the default.
size_t LargeEnvelopeCells();

/// Whether `env` is written in the large form (uniform and more cells than the threshold).
bool IsLargeEnvelope(const Envelope& env);

/// Reads the cells of a large envelope from its envelope.csv (`path`) into `env`, whose
/// panels are already read (from the summary): rows in cell order, panel after panel, each
/// panel's cells v_t-major. Means come back at the CSV's precision (6 to 7 decimals).
/// Corruption naming the file and line when a row does not fit the panels.
Status ReadEnvelopeCsvCells(const std::string& path, size_t rows, Envelope* env);

}  // namespace perch::envelope
