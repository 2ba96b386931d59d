#include "client/envelope/outputs.h"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>

#include "client/plot/envelope_plot.h"

namespace perch::envelope {

Status MakeDirectories(const std::string& dir) {
  std::string partial;
  for (size_t i = 0; i <= dir.size(); ++i) {
    if (i == dir.size() || dir[i] == '/') {
      partial = dir.substr(0, i);
      if (partial.empty()) continue;
      if (::mkdir(partial.c_str(), 0755) != 0 && errno != EEXIST) {
        return Status::IoError(partial + ": cannot create directory (" + std::strerror(errno) +
                               ")");
      }
    }
  }
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
    return Status::IoError(dir + ": not a directory");
  }
  return Status::Ok();
}

Status WriteEnvelopeOutputs(const std::string& dir, const Envelope& env, const Provenance& prov,
                            const perch::v1::SweepSpec& resolved,
                            const std::vector<MeasuredPoint>& measured) {
  PERCH_RETURN_IF_ERROR(MakeDirectories(dir));
  PERCH_RETURN_IF_ERROR(WriteEnvelopeCsv(env, prov, dir + "/envelope.csv"));
  PERCH_RETURN_IF_ERROR(
      WriteEnvelopeCsvMetadata(prov, "envelope.csv", dir + "/envelope.csv-metadata.json"));
  PERCH_RETURN_IF_ERROR(WriteEnvelopeJson(env, prov, resolved, dir + "/envelope.json"));
  plot::PlotOptions options;
  options.title = prov.sweep_name + (prov.complete ? "" : " (incomplete)");
  options.measured = measured;
  return plot::WriteEnvelopePlots(env, options, dir + "/envelope.svg", dir + "/envelope.png");
}

}  // namespace perch::envelope
