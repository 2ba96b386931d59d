// The envelope files of a sweep, rendered in memory with the code `perch run` and
// `perch envelope ID --out DIR` write them with (client/envelope/outputs.h), so the REST
// API's downloads are the same bytes.
#pragma once

#include <string>

#include "common/util/status.h"
#include "service/api/api_source.h"

namespace perch::api {

/// True for the five names an envelope is delivered as (envelope.csv, ...).
bool IsEnvelopeFile(const std::string& name);

/// Writes the sweep's outputs into a private temporary directory and returns the bytes of
/// `name` (one of IsEnvelopeFile's names); the directory is removed.
StatusOr<std::string> RenderEnvelopeFile(const SweepView& view, const std::string& name);

/// cairo names an SVG's top group after the surface's process-wide serial number
/// (`<g id="surfaceN">`), so the same figure drawn later in a long-running process differs
/// from the one-shot CLI's (`surface1`, its first surface) in that one attribute: set it to 1.
std::string NormaliseSvgSurfaceId(std::string svg);

/// The whole of a file (NotFound naming it if it cannot be read).
StatusOr<std::string> ReadWholeFile(const std::string& path);

}  // namespace perch::api
