// What `perch optimize --resume DIR` continues from: DIR/.perch-optimize/, written while a
// study runs and removed when it completes.
//   study.json        format perch.optimize-state.v1: the spec file (absolute path) and a
//                     fingerprint of the resolved problem (the spec and its base sweep)
//   evaluations.jsonl one line per evaluation computed: its key (design and seed) and every
//                     figure, written as it ends (a killed study keeps all but the last)
// The study is deterministic given its evaluations, so a resumed study re-takes every
// decision of the interrupted one from the journal and ends with the same files as an
// uninterrupted run (wall times aside).
#pragma once

#include <map>
#include <string>

#include "client/optimize/evaluator.h"
#include "client/optimize/spec_loader.h"
#include "common/util/status.h"

namespace perch::optimize {

/// DIR/.perch-optimize
std::string StudyStateDir(const std::string& out_dir);

/// The fingerprint of a resolved problem (16 hex digits): its spec and base sweep.
std::string ProblemFingerprint(const Problem& problem);

/// Appends evaluations to DIR/.perch-optimize/evaluations.jsonl.
class StudyJournal {
 public:
  /// Starts a study's state in `out_dir`: study.json for `spec_file`/`problem` and, unless
  /// `keep` (a resume), an empty journal.
  static StatusOr<StudyJournal> Open(const std::string& out_dir, const std::string& spec_file,
                                     const Problem& problem, bool keep);
  StudyJournal() = default;  // writes nothing
  StudyJournal(StudyJournal&& other) noexcept;
  StudyJournal& operator=(StudyJournal&& other) noexcept;
  StudyJournal(const StudyJournal&) = delete;
  StudyJournal& operator=(const StudyJournal&) = delete;
  ~StudyJournal();

  /// One line, flushed.
  void Append(const std::string& key, const Evaluation& e);

 private:
  explicit StudyJournal(std::FILE* file) : file_(file) {}
  std::FILE* file_ = nullptr;
};

struct StudyState {
  std::string spec_file;
  std::string fingerprint;
  std::map<std::string, Evaluation> evaluations;  // by Evaluator::Key
};

/// Reads DIR/.perch-optimize (NotFound: no interrupted study there). A journal's torn last
/// line (a kill mid-write) is ignored.
StatusOr<StudyState> ReadStudyState(const std::string& out_dir);

/// Removes DIR/.perch-optimize (no error if absent).
void RemoveStudyState(const std::string& out_dir);

}  // namespace perch::optimize
