#include "service/api/envelope_files.h"

#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "client/envelope/outputs.h"

namespace perch::api {

bool IsEnvelopeFile(const std::string& name) {
  return name == "envelope.csv" || name == "envelope.csv-metadata.json" ||
         name == "envelope.json" || name == "envelope.svg" || name == "envelope.png";
}

StatusOr<std::string> ReadWholeFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::NotFound(path + ": cannot be read");
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

std::string NormaliseSvgSurfaceId(std::string svg) {
  static const std::string kOpen = "<g id=\"surface";
  const size_t at = svg.find(kOpen);
  if (at == std::string::npos || svg.find(kOpen, at + 1) != std::string::npos) return svg;
  size_t end = at + kOpen.size();
  while (end < svg.size() && std::isdigit(static_cast<unsigned char>(svg[end]))) ++end;
  if (end == at + kOpen.size() || svg.compare(end, 2, "\">") != 0) return svg;
  svg.replace(at + kOpen.size(), end - at - kOpen.size(), "1");
  return svg;
}

StatusOr<std::string> RenderEnvelopeFile(const SweepView& view, const std::string& name) {
  if (!IsEnvelopeFile(name)) return Status::NotFound("no envelope file '" + name + "'");
  std::string dir = (std::filesystem::temp_directory_path() / "perch-api-XXXXXX").string();
  if (::mkdtemp(dir.data()) == nullptr) {
    return Status::IoError("cannot create a temporary directory for the envelope files");
  }
  Status st = envelope::WriteEnvelopeOutputs(dir, view.envelope, view.provenance, view.spec, {});
  StatusOr<std::string> bytes =
      st.ok() ? ReadWholeFile(dir + "/" + name) : StatusOr<std::string>(st);
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  if (bytes.ok() && name == "envelope.svg") *bytes = NormaliseSvgSurfaceId(*bytes);
  return bytes;
}

}  // namespace perch::api
