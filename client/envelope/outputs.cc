#include "client/envelope/outputs.h"

#include <dirent.h>
#include <google/protobuf/util/message_differencer.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <vector>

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

namespace {

// Names in `dir` (without . and ..), sorted; empty if it cannot be read.
std::vector<std::string> Entries(const std::string& dir) {
  std::vector<std::string> names;
  if (DIR* d = ::opendir(dir.c_str())) {
    while (const dirent* e = ::readdir(d)) {
      const std::string name = e->d_name;
      if (name != "." && name != "..") names.push_back(name);
    }
    ::closedir(d);
  }
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace

Status CheckOutputDirectory(const std::string& dir, const perch::v1::SweepSpec& resolved,
                            bool force, const std::string& flag) {
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0) return Status::Ok();  // created when written
  if (!S_ISDIR(st.st_mode)) {
    return Status::InvalidArgument(flag + " " + dir + ": exists and is not a directory");
  }
  const std::vector<std::string> names = Entries(dir);
  if (names.empty() || force) return Status::Ok();
  std::string holds;
  perch::v1::SweepSpec earlier;
  // A run of this sweep killed before it wrote an envelope left only its checkpoint.
  perch::v1::SweepSpec checkpointed;
  if (std::ifstream in(dir + "/.perch-run/sweep.binpb", std::ios::binary);
      in && checkpointed.ParseFromIstream(&in) &&
      google::protobuf::util::MessageDifferencer::Equals(checkpointed, resolved)) {
    return Status::Ok();
  }
  Provenance prov;
  auto env = ReadEnvelopeJson(dir + "/envelope.json", &prov, &earlier);
  if (env.ok()) {
    if (google::protobuf::util::MessageDifferencer::Equals(earlier, resolved)) {
      return Status::Ok();  // an earlier output of this very sweep: replaced in place
    }
    holds = "the envelope of " + (earlier.name() == resolved.name()
                                      ? "sweep '" + earlier.name() + "' run with different settings"
                                      : "another sweep, '" + earlier.name() + "'");
  } else {
    std::string list;
    for (size_t i = 0; i < names.size() && i < 4; ++i) list += (i ? ", " : "") + names[i];
    if (names.size() > 4) list += ", ...";
    holds = std::to_string(names.size()) + " file" + (names.size() == 1 ? "" : "s") +
            (names.size() == 1 ? " that is" : " that are") + " not a perch envelope (" + list + ")";
  }
  return Status::InvalidArgument(flag + " " + dir + " already holds " + holds +
                                 "; nothing was written. Give a new or empty directory, or add "
                                 "--force to overwrite it");
}

void RemoveStaleOutputs(const std::string& dir, bool keep_samples) {
  for (const std::string& name : Entries(dir)) {
    const bool stale = (!keep_samples && name == "samples.csv") ||
                       name.rfind("envelope-measured.", 0) == 0 ||
                       (name.size() > 4 && name.compare(name.size() - 4, 4, ".tmp") == 0) ||
                       (name.size() > 5 && name.compare(name.size() - 5, 5, ".part") == 0);
    if (stale) ::unlink((dir + "/" + name).c_str());
  }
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
