#include "client/optimize/study_state.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "common/util/atomic_file.h"
#include "common/util/fnv.h"

namespace perch::optimize {
namespace {

constexpr const char* kFormat = "perch.optimize-state.v1";

nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }
double FromJson(const nlohmann::json& j) { return j.is_number() ? j.get<double>() : kNaN; }

}  // namespace

std::string StudyStateDir(const std::string& out_dir) { return out_dir + "/.perch-optimize"; }

std::string ProblemFingerprint(const Problem& problem) {
  uint64_t h = Fnv1a64(DeterministicBytes(problem.spec));
  h = Fnv1a64(DeterministicBytes(problem.base), h);
  return Hex64(h);
}

StatusOr<StudyJournal> StudyJournal::Open(const std::string& out_dir, const std::string& spec_file,
                                          const Problem& problem, bool keep) {
  const std::string dir = StudyStateDir(out_dir);
  ::mkdir(out_dir.c_str(), 0755);
  if (::mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST) {
    return Status::IoError(dir + ": cannot create the study's state directory");
  }
  nlohmann::json j;
  j["format"] = kFormat;
  j["spec"] = spec_file;
  j["fingerprint"] = ProblemFingerprint(problem);
  PERCH_RETURN_IF_ERROR(WriteFileAtomically(dir + "/study.json", j.dump(2) + "\n"));
  const std::string journal = dir + "/evaluations.jsonl";
  std::FILE* f = std::fopen(journal.c_str(), keep ? "a" : "w");
  if (f == nullptr) return Status::IoError(journal + ": cannot write");
  return StudyJournal(f);
}

StudyJournal::StudyJournal(StudyJournal&& other) noexcept : file_(other.file_) {
  other.file_ = nullptr;
}

StudyJournal& StudyJournal::operator=(StudyJournal&& other) noexcept {
  if (this != &other) {
    if (file_) std::fclose(file_);
    file_ = other.file_;
    other.file_ = nullptr;
  }
  return *this;
}

StudyJournal::~StudyJournal() {
  if (file_) std::fclose(file_);
}

void StudyJournal::Append(const std::string& key, const Evaluation& e) {
  if (!file_) return;
  nlohmann::json j;
  j["key"] = key;
  j["objective"] = Num(e.objective);
  j["second"] = Num(e.second);
  nlohmann::json figures = nlohmann::json::array();
  for (double v : e.figures) figures.push_back(Num(v));
  j["figures"] = figures;
  j["trajectories"] = e.trajectories;
  if (!e.status.ok()) j["error"] = e.status.message();
  const std::string line = j.dump() + "\n";
  std::fwrite(line.data(), 1, line.size(), file_);
  std::fflush(file_);
}

StatusOr<StudyState> ReadStudyState(const std::string& out_dir) {
  const std::string dir = StudyStateDir(out_dir);
  std::ifstream in(dir + "/study.json");
  if (!in) {
    return Status::NotFound(out_dir +
                            ": nothing to resume (no .perch-optimize/study.json: only a perch "
                            "optimize study that was interrupted leaves one)");
  }
  StudyState state;
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    if (j.value("format", "") != kFormat) {
      return Status::Corruption(dir + "/study.json: not " + std::string(kFormat));
    }
    state.spec_file = j.at("spec").get<std::string>();
    state.fingerprint = j.at("fingerprint").get<std::string>();
  } catch (const std::exception& e) {
    return Status::Corruption(dir + "/study.json: " + e.what());
  }
  std::ifstream journal(dir + "/evaluations.jsonl");
  for (std::string line; std::getline(journal, line);) {
    try {
      const nlohmann::json j = nlohmann::json::parse(line);
      Evaluation e;
      e.objective = FromJson(j.at("objective"));
      e.second = FromJson(j.at("second"));
      const auto& figures = j.at("figures");
      for (size_t k = 0; k < 6 && k < figures.size(); ++k) e.figures[k] = FromJson(figures[k]);
      e.trajectories = j.at("trajectories").get<uint64_t>();
      if (j.contains("error")) e.status = Status::InvalidArgument(j["error"].get<std::string>());
      state.evaluations[j.at("key").get<std::string>()] = e;
    } catch (const std::exception&) {
      break;  // a torn last line: the evaluation it held is run again
    }
  }
  return state;
}

void RemoveStudyState(const std::string& out_dir) {
  const std::string dir = StudyStateDir(out_dir);
  ::unlink((dir + "/evaluations.jsonl").c_str());
  ::unlink((dir + "/study.json").c_str());
  ::rmdir(dir.c_str());
}

}  // namespace perch::optimize
