#include "service/api/coordinator_source.h"

#include <google/protobuf/util/json_util.h>
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>

#include "client/envelope/build_envelope.h"
#include "client/sweep/sweep_loader.h"
#include "service/api/envelope_files.h"

namespace perch::api {
namespace {

// Replies of the coordinator carry only a message; the API needs its kind for the HTTP code.
Status ReplyError(const std::string& message) {
  if (message.rfind("no sweep", 0) == 0) return Status::NotFound(message);
  if (message.find("cannot be written") != std::string::npos ||
      message.find("could not be stored") != std::string::npos) {
    return Status::Unavailable(message);
  }
  return Status::InvalidArgument(message);
}

// The file name a submitted text stands for in messages: its last path component, or
// "sweep.yaml".
std::string FileName(const std::string& name) {
  std::string base = std::filesystem::path(name).filename().string();
  std::string clean;
  for (char c : base) {
    if (std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '_') clean += c;
  }
  if (clean.empty() || clean[0] == '.') clean = "sweep.yaml";
  return clean;
}

// A sweep sent over HTTP is read on the coordinator's machine: `extends` and `model_file`
// would name that machine's files, so they are refused (the CLI resolves them locally).
Status RefuseFileReferences(const std::string& text, const std::string& name) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception&) {
    return Status::Ok();  // the loader reports the syntax error with its line
  }
  if (!root.IsMap()) return Status::Ok();
  for (const char* key : {"extends", "model_file"}) {
    if (const YAML::Node n = root[key]) {
      return Status::InvalidArgument(
          name + ":" + std::to_string(n.Mark().line + 1) + ":" +
          std::to_string(n.Mark().column + 1) + ": " + key +
          ": a sweep submitted over the REST API cannot name other files (they would be read "
          "on the coordinator's machine); inline them, or submit with `perch submit FILE` or "
          "Python's perch.Client(url).submit(FILE), which resolve them where the files are");
    }
  }
  return Status::Ok();
}

// A resolved sweep: JSON of perch.v1.SweepSpec whose every configuration carries its
// resolved_model (what perch.Client(url).submit sends: the CLI's loader ran where the files
// are, as `perch submit` runs it before sending over DDS). Nothing in it names a file that
// would be read; the coordinator checks it as it checks a DDS submit. Anything else
// (YAML, or a JSON sweep as a user writes it) is nullopt: the loader reads it.
std::optional<perch::v1::SweepSpec> ResolvedSpec(const std::string& text) {
  perch::v1::SweepSpec spec;
  if (!google::protobuf::util::JsonStringToMessage(text, &spec).ok()) return std::nullopt;
  if (spec.configurations_size() == 0 || !spec.extends().empty()) return std::nullopt;
  for (const auto& c : spec.configurations()) {
    if (!c.has_resolved_model()) return std::nullopt;
  }
  return spec;
}

}  // namespace

StatusOr<std::unique_ptr<CoordinatorSource>> CoordinatorSource::Open(const std::string& db) {
  auto store = service::Store::Open(db);
  if (!store.ok()) return store.status().WithContext("REST API reader");
  std::unique_ptr<CoordinatorSource> s(new CoordinatorSource());
  s->reader_ = std::move(*store);
  return s;
}

void CoordinatorSource::Pump(service::Coordinator& coordinator) {
  std::deque<std::shared_ptr<Pending>> batch;
  {
    std::lock_guard<std::mutex> lock(queue_mu_);
    batch.swap(queue_);
  }
  bool changed = !batch.empty();
  for (auto& p : batch) p->reply.set_value(coordinator.Answer(p->request));
  const service::CoordinatorMetrics m = coordinator.snapshot();
  if (m.jobs_completed != last_jobs_completed_ || m.requests != last_requests_) changed = true;
  last_jobs_completed_ = m.jobs_completed;
  last_requests_ = m.requests;
  if (changed) {
    std::lock_guard<std::mutex> lock(change_mu_);
    ++generation_;
    change_cv_.notify_all();
  }
}

void CoordinatorSource::Shutdown() {
  std::deque<std::shared_ptr<Pending>> batch;
  {
    std::lock_guard<std::mutex> lock(queue_mu_);
    stopping_ = true;
    batch.swap(queue_);
  }
  for (auto& p : batch) {
    perch::v1::ClientReply r;
    r.set_ok(false);
    r.set_error("the coordinator is stopping");
    p->reply.set_value(r);
  }
  std::lock_guard<std::mutex> lock(change_mu_);
  ++generation_;
  change_cv_.notify_all();
}

StatusOr<perch::v1::ClientReply> CoordinatorSource::Call(perch::v1::ClientRequest req) {
  auto p = std::make_shared<Pending>();
  p->request = std::move(req);
  std::future<perch::v1::ClientReply> f = p->reply.get_future();
  {
    std::lock_guard<std::mutex> lock(queue_mu_);
    if (stopping_) return Status::Unavailable("the coordinator is stopping");
    queue_.push_back(p);
  }
  // The loop answers within one step (20 ms); a store stalled on a full disk may take longer.
  if (f.wait_for(std::chrono::seconds(30)) != std::future_status::ready) {
    return Status::Unavailable("the coordinator did not answer within 30 s");
  }
  perch::v1::ClientReply reply = f.get();
  if (!reply.ok()) return ReplyError(reply.error());
  return reply;
}

StatusOr<std::vector<perch::v1::SweepStatus>> CoordinatorSource::ListSweeps() {
  perch::v1::ClientRequest req;
  req.mutable_status();
  auto reply = Call(req);
  if (!reply.ok()) return reply.status();
  return std::vector<perch::v1::SweepStatus>(reply->sweeps().begin(), reply->sweeps().end());
}

StatusOr<perch::v1::SweepStatus> CoordinatorSource::GetStatus(const std::string& id) {
  perch::v1::ClientRequest req;
  req.mutable_status()->set_sweep_id(id);
  auto reply = Call(req);
  if (!reply.ok()) return reply.status();
  if (reply->sweeps_size() != 1) return Status::NotFound("no sweep '" + id + "'");
  return reply->sweeps(0);
}

StatusOr<CoordinatorSource::Spec> CoordinatorSource::SpecOf(const std::string& id,
                                                            perch::v1::SweepStatus* status) {
  {
    std::lock_guard<std::mutex> lock(spec_mu_);
    if (auto it = specs_.find(id); it != specs_.end() && !status) return it->second;
  }
  perch::v1::ClientRequest req;
  req.mutable_envelope()->set_sweep_id(id);
  req.mutable_envelope()->set_first_cell(0);
  req.mutable_envelope()->set_max_cells(1);
  auto reply = Call(req);
  if (!reply.ok()) return reply.status();
  if (status && reply->sweeps_size() == 1) *status = reply->sweeps(0);
  std::lock_guard<std::mutex> lock(spec_mu_);
  if (auto it = specs_.find(id); it != specs_.end()) return it->second;
  auto layout = runner::SweepLayout::Build(reply->spec());
  if (!layout.ok()) return layout.status();
  Spec s{reply->spec(), std::make_shared<const runner::SweepLayout>(std::move(*layout))};
  specs_[id] = s;
  return s;
}

StatusOr<SweepView> CoordinatorSource::GetSweep(const std::string& id) {
  SweepView v;
  auto spec = SpecOf(id, &v.status);
  if (!spec.ok()) return spec.status();
  v.spec = spec->spec;
  const runner::SweepLayout& layout = *spec->layout;
  std::lock_guard<std::mutex> lock(reader_mu_);
  // One read transaction: the cells and the feed position are of the same commit.
  if (Status st = reader_->BeginRead(); !st.ok()) return st;
  auto cursor = reader_->LastResultRow(id);
  if (!cursor.ok()) {
    reader_->Rollback();
    return cursor.status();
  }
  auto cells = reader_->LoadCells(id, 0, layout.num_cells());
  reader_->Rollback();
  if (!cells.ok()) return cells.status();
  v.cursor = static_cast<uint64_t>(*cursor);
  v.envelope = envelope::BuildEnvelope(v.spec.name(), layout, *cells);
  v.provenance = envelope::MakeProvenance(v.spec, v.envelope.complete);
  return v;
}

StatusOr<std::string> CoordinatorSource::EnvelopeFile(const std::string& id,
                                                      const std::string& name) {
  if (!IsEnvelopeFile(name)) return Status::NotFound("no envelope file '" + name + "'");
  auto v = GetSweep(id);
  if (!v.ok()) return v.status();
  return RenderEnvelopeFile(*v, name);
}

StatusOr<std::vector<perch::v1::WorkerInfo>> CoordinatorSource::Workers() {
  perch::v1::ClientRequest req;
  req.mutable_workers();
  auto reply = Call(req);
  if (!reply.ok()) return reply.status();
  return std::vector<perch::v1::WorkerInfo>(reply->workers().begin(), reply->workers().end());
}

StatusOr<std::string> CoordinatorSource::Submit(const std::string& text, const std::string& name,
                                                const std::string& submitter) {
  if (std::optional<perch::v1::SweepSpec> resolved = ResolvedSpec(text)) {
    perch::v1::ClientRequest req;
    *req.mutable_submit()->mutable_spec() = std::move(*resolved);
    req.mutable_submit()->set_submitter(submitter);
    auto reply = Call(req);
    if (!reply.ok()) return reply.status();
    return reply->sweep_id();
  }
  const std::string file = FileName(name);
  PERCH_RETURN_IF_ERROR(RefuseFileReferences(text, file));
  // The CLI's loader reads a file: the text goes into a private directory under its name,
  // and the directory is taken out of the messages again.
  std::string dir = (std::filesystem::temp_directory_path() / "perch-submit-XXXXXX").string();
  if (::mkdtemp(dir.data()) == nullptr) return Status::IoError("cannot create a temporary file");
  const std::string path = dir + "/" + file;
  {
    std::ofstream out(path, std::ios::binary);
    out << text;
  }
  StatusOr<perch::v1::SweepSpec> spec = cli::LoadSweep(path);
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  if (!spec.ok()) {
    std::string msg = spec.status().message();
    for (size_t at; (at = msg.find(dir + "/")) != std::string::npos;) msg.erase(at, dir.size() + 1);
    return Status::InvalidArgument(msg);
  }
  perch::v1::ClientRequest req;
  *req.mutable_submit()->mutable_spec() = *spec;
  req.mutable_submit()->set_submitter(submitter);
  auto reply = Call(req);
  if (!reply.ok()) return reply.status();
  return reply->sweep_id();
}

StatusOr<perch::v1::SweepStatus> CoordinatorSource::Cancel(const std::string& id) {
  perch::v1::ClientRequest req;
  req.mutable_cancel()->set_sweep_id(id);
  auto reply = Call(req);
  if (!reply.ok()) {
    // The coordinator says "no sweep 'x'" for cancel too.
    return reply.status();
  }
  if (reply->sweeps_size() != 1) return Status::NotFound("no sweep '" + id + "'");
  return reply->sweeps(0);
}

StatusOr<ChangeSet> CoordinatorSource::Changes(const std::string& id, uint64_t after) {
  auto spec = SpecOf(id, nullptr);
  if (!spec.ok()) return spec.status();
  const runner::SweepLayout& layout = *spec->layout;
  // At most this many stored results per batch: a reconnect after a long absence (or the
  // first connection to a finished 10^5-cell sweep) is sent in pieces, each with its position.
  constexpr int kRowsPerBatch = 256;
  ChangeSet out;
  out.cursor = after;
  std::lock_guard<std::mutex> lock(reader_mu_);
  if (Status st = reader_->BeginRead(); !st.ok()) return st;
  auto rows = reader_->ResultsSince(id, static_cast<int64_t>(after), kRowsPerBatch);
  if (!rows.ok()) {
    reader_->Rollback();
    return rows.status();
  }
  std::set<uint32_t> cells;
  for (const auto& r : *rows) {
    for (uint32_t c : r.cells) {
      if (c < layout.num_cells()) cells.insert(c);
    }
    out.cursor = static_cast<uint64_t>(r.row);
  }
  out.more = rows->size() == static_cast<size_t>(kRowsPerBatch);
  if (!cells.empty()) {
    const uint32_t first = *cells.begin(), last = *cells.rbegin();
    auto agg = reader_->LoadCells(id, first, last - first + 1);
    if (!agg.ok()) {
      reader_->Rollback();
      return agg.status();
    }
    for (uint32_t c : cells) {
      out.cells.emplace_back(c, envelope::BuildCellStats(layout, c, (*agg)[c - first]));
    }
  }
  reader_->Rollback();
  return out;
}

uint64_t CoordinatorSource::WaitForChange(uint64_t seen, int timeout_ms) {
  std::unique_lock<std::mutex> lock(change_mu_);
  change_cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms),
                      [&] { return generation_ != seen; });
  return generation_;
}

}  // namespace perch::api
