// The REST API's view of envelope directories written by `perch run --out DIR` (or
// `perch envelope ID --out DIR`), for `perch serve DIR...`: read-only, no coordinator. Each
// directory is a sweep whose id is the directory's name; its files are served as they are
// on disk, and envelope.json is read again at every request (a re-run shows at once).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "service/api/api_source.h"

namespace perch::api {

class DirectorySource : public ApiSource {
 public:
  /// Every directory must hold an envelope.json; the error names the first that does not.
  static StatusOr<std::unique_ptr<DirectorySource>> Open(const std::vector<std::string>& dirs);

  bool read_only() const override { return true; }
  std::string kind() const override { return "directories"; }
  StatusOr<std::vector<perch::v1::SweepStatus>> ListSweeps() override;
  StatusOr<perch::v1::SweepStatus> GetStatus(const std::string& id) override;
  StatusOr<SweepView> GetSweep(const std::string& id) override;
  StatusOr<std::string> EnvelopeFile(const std::string& id, const std::string& name) override;
  StatusOr<std::vector<perch::v1::WorkerInfo>> Workers() override;
  StatusOr<std::string> Submit(const std::string&, const std::string&, const std::string&) override;
  StatusOr<perch::v1::SweepStatus> Cancel(const std::string& id) override;
  StatusOr<ChangeSet> Changes(const std::string& id, uint64_t after) override;
  uint64_t WaitForChange(uint64_t seen, int timeout_ms) override;

  /// (id, directory) pairs in the order given.
  const std::vector<std::pair<std::string, std::string>>& sweeps() const { return dirs_; }

 private:
  DirectorySource() = default;
  StatusOr<std::string> DirOf(const std::string& id) const;
  std::vector<std::pair<std::string, std::string>> dirs_;
};

}  // namespace perch::api
