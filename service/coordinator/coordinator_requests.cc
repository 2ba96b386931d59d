// Client requests: submit, status, envelope pages, cancel and the worker list, with the
// per-client reply cache that answers a resent request without executing it twice.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>

#include "client/envelope/adaptive_sequence.h"
#include "service/coordinator/coordinator.h"
#include "worker/runner/job_runner.h"

namespace perch::service {
namespace {

std::string MakeSweepId(const std::string& name) {
  std::string base;
  for (char c : name) {
    if (std::isalnum(static_cast<unsigned char>(c))) {
      base += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    } else if (!base.empty() && base.back() != '-') {
      base += '-';
    }
    if (base.size() >= 24) break;
  }
  while (!base.empty() && base.back() == '-') base.pop_back();
  if (base.empty()) base = "sweep";
  return base + "-" + HexId(RandomId()).substr(0, 8);
}

}  // namespace

perch::v1::SweepStatus Coordinator::StatusOf(const SweepState& s) const {
  perch::v1::SweepStatus st;
  st.set_sweep_id(s.row.sweep_id);
  st.set_name(s.row.name);
  st.set_state(s.row.state);
  st.set_trajectories_total(s.row.trajectories_total);
  st.set_trajectories_done(s.trajectories_done);
  st.set_jobs_total(static_cast<uint32_t>(s.jobs.size()));
  st.set_jobs_done(s.jobs_done);
  st.set_jobs_running(s.in_flight);
  for (uint64_t v : s.by_outcome) st.add_by_outcome(v);
  // From the stored submit and finish times: a finished sweep's figures stay put, and a
  // coordinator restart does not reset them.
  const int64_t end_ms = s.row.finished_ms > 0 ? s.row.finished_ms : clock_->WallMs();
  const double elapsed = std::max<int64_t>(0, end_ms - s.row.submitted_ms) / 1000.0;
  st.set_elapsed_s(elapsed);
  st.set_submitted_unix_ms(s.row.submitted_ms);
  st.set_finished_unix_ms(s.row.finished_ms);
  st.set_trajectories_per_second(elapsed > 0 ? s.trajectories_done / elapsed : 0);
  st.set_submitter(s.row.submitter);
  st.set_error(s.row.error);
  if (s.rounds) AdaptiveStatusOf(s, st.mutable_adaptive());
  return st;
}

void Coordinator::Reply(perch::v1::ClientReply& reply) {
  if (Status st = bus_->PublishMessage(Topic::kReplies, reply.client_id(), reply); !st.ok()) {
    spdlog::warn("reply to client {}: {}", HexId(reply.client_id()), st.message());
  }
}

StatusOr<std::string> Coordinator::Submit(const perch::v1::SubmitRequest& req) {
  if (!store_ok_) {
    return Status::Unavailable("the coordinator's database cannot be written (" + store_error_ +
                               "); new sweeps are refused until it can");
  }
  if (auto issue = runner::CheckSweep(req.spec(), /*resolved=*/true)) {
    return Status::InvalidArgument(issue->path + ": " + issue->message);
  }
  const bool adaptive = req.spec().has_adaptive();
  if (auto issue = envelope::CheckAdaptive(req.spec())) {
    return Status::InvalidArgument(issue->path + ": " + issue->message);
  }
  StatusOr<std::shared_ptr<const runner::SweepProgram>> program =
      runner::SweepProgram::Make(req.spec());
  if (!program.ok()) return program.status();
  const runner::SweepLayout& layout = (*program)->layout();
  runner::JobSize size = options_.job_size;
  if (req.cells_per_job() > 0) size.cells = req.cells_per_job();
  if (req.samples_per_job() > 0) size.samples = req.samples_per_job();
  // An adaptive sweep's jobs come round by round (coordinator_adaptive.cc), from none.
  const std::vector<runner::Job> jobs =
      adaptive ? std::vector<runner::Job>{}
               : runner::PlanJobs(layout.num_cells(), layout.samples_per_cell(), size);
  SweepRow row;
  row.sweep_id = MakeSweepId(req.spec().name());
  row.name = req.spec().name();
  row.submitter = req.submitter();
  row.spec = req.spec();
  row.state = "running";
  row.cells = layout.num_cells();
  row.samples_per_cell =
      adaptive ? envelope::SettingsOf(req.spec()).max_samples : layout.samples_per_cell();
  row.jobs_total = static_cast<uint32_t>(jobs.size());
  row.trajectories_total = adaptive ? 0 : layout.total_trajectories();
  row.submitted_ms = clock_->WallMs();
  // The sweep is stored (and committed) before it is acknowledged.
  Status st = store_->InsertSweep(row, jobs);
  if (st.ok()) st = store_->Commit();
  if (!st.ok()) {
    store_->Rollback();
    SetStoreError(st);
    return Status::Unavailable("the sweep could not be stored: " + st.message());
  }
  if (Status b = store_->Begin(); !b.ok()) SetStoreError(b);
  std::vector<JobRow> job_rows;
  for (const auto& j : jobs) job_rows.push_back({j, false, 0});
  const std::string id = row.sweep_id;
  const size_t index = AddSweep(std::move(row), job_rows);
  PublishSweep(*sweeps_[index], false);
  if (adaptive) {
    spdlog::info("sweep {} submitted by {}: adaptive, {} grid cells", id, req.submitter(),
                 layout.num_cells());
    SweepState& s = *sweeps_[index];
    s.rounds = std::make_unique<AdaptiveRounds>(s.row.spec, s.layout, std::vector<RoundRow>{});
    AdvanceAdaptive(index);  // round 1, stored with its jobs
  } else {
    spdlog::info("sweep {} submitted by {}: {} cells x {} samples in {} jobs", id, req.submitter(),
                 layout.num_cells(), layout.samples_per_cell(), jobs.size());
  }
  std::lock_guard<std::mutex> lock(metrics_mu_);
  ++metrics_.sweeps_submitted;
  return id;
}

void Coordinator::HandleRequest(const Message& m) {
  perch::v1::ClientRequest req;
  if (m.kind != perch::v1::ClientRequest::descriptor()->full_name() ||
      !req.ParseFromString(m.payload) || req.client_id() == 0 || req.client_id() != m.key) {
    Reject("malformed_request");
    return;
  }
  {
    std::lock_guard<std::mutex> lock(metrics_mu_);
    ++metrics_.requests;
  }
  if (auto cached = replies_.find(req.client_id());
      cached != replies_.end() && cached->second.request_id() == req.request_id()) {
    Reply(cached->second);  // a resent request: answer again, do not execute again
    return;
  }
  perch::v1::ClientReply reply = Execute(req);
  if (req.body_case() == perch::v1::ClientRequest::BODY_NOT_SET) Reject("malformed_request");
  Reply(reply);
  // Envelope pages are idempotent and large: a resent one is simply read again.
  if (req.body_case() == perch::v1::ClientRequest::kEnvelope) return;
  if (!replies_.count(req.client_id())) {
    reply_order_.push_back(req.client_id());
    if (reply_order_.size() > 256) {
      replies_.erase(reply_order_.front());
      reply_order_.pop_front();
    }
  }
  replies_[req.client_id()] = std::move(reply);
}

perch::v1::ClientReply Coordinator::Answer(const perch::v1::ClientRequest& req) {
  // Between steps no transaction is open: this request's writes get one of their own.
  const bool own = store_ok_ && !store_->in_transaction();
  if (own) {
    if (Status st = store_->Begin(); !st.ok()) SetStoreError(st);
  }
  perch::v1::ClientReply reply = Execute(req);
  if (own && store_->in_transaction()) {
    if (Status st = store_->Commit(); !st.ok()) SetStoreError(st);
  }
  return reply;
}

perch::v1::ClientReply Coordinator::Execute(const perch::v1::ClientRequest& req) {
  perch::v1::ClientReply reply;
  reply.set_client_id(req.client_id());
  reply.set_request_id(req.request_id());
  reply.set_ok(true);
  auto find = [&](const std::string& id) -> SweepState* {
    auto it = sweep_index_.find(id);
    return it == sweep_index_.end() ? nullptr : sweeps_[it->second].get();
  };
  switch (req.body_case()) {
    case perch::v1::ClientRequest::kSubmit: {
      StatusOr<std::string> id = Submit(req.submit());
      if (id.ok()) {
        reply.set_sweep_id(*id);
      } else {
        reply.set_ok(false);
        reply.set_error(id.status().message());
      }
      break;
    }
    case perch::v1::ClientRequest::kStatus: {
      const std::string& id = req.status().sweep_id();
      if (id.empty()) {
        for (const auto& s : sweeps_) *reply.add_sweeps() = StatusOf(*s);
      } else if (SweepState* s = find(id)) {
        *reply.add_sweeps() = StatusOf(*s);
      } else {
        reply.set_ok(false);
        reply.set_error("no sweep '" + id + "' (perch status lists them)");
      }
      break;
    }
    case perch::v1::ClientRequest::kEnvelope: {
      SweepState* s = find(req.envelope().sweep_id());
      if (!s) {
        reply.set_ok(false);
        reply.set_error("no sweep '" + req.envelope().sweep_id() + "' (perch status lists them)");
        break;
      }
      if (s->row.spec.has_adaptive()) {
        if (!s->rounds) {
          reply.set_ok(false);
          reply.set_error("sweep " + s->row.sweep_id +
                          ": its adaptive rounds are not loaded (the database failed; see the "
                          "coordinator's log); ask again when it is back");
          break;
        }
        AdaptiveEnvelopePage(*s, req.envelope(), &reply);
        *reply.add_sweeps() = StatusOf(*s);
        break;
      }
      const uint32_t total = s->layout.num_cells();
      const uint32_t first = std::min(req.envelope().first_cell(), total);
      const uint32_t count = std::min<uint32_t>(
          total - first,
          std::max<uint32_t>(1, std::min<uint32_t>(req.envelope().max_cells(), 4096)));
      StatusOr<std::vector<runner::CellAggregate>> cells =
          store_->LoadCells(s->row.sweep_id, first, count);
      if (!cells.ok()) {
        reply.set_ok(false);
        reply.set_error(cells.status().message());
        break;
      }
      if (first == 0) *reply.mutable_spec() = s->row.spec;
      reply.set_total_cells(total);
      reply.set_first_cell(first);
      for (uint32_t i = 0; i < count; ++i) ToWire(first + i, (*cells)[i], reply.add_cells());
      *reply.add_sweeps() = StatusOf(*s);
      break;
    }
    case perch::v1::ClientRequest::kCancel: {
      SweepState* s = find(req.cancel().sweep_id());
      if (!s) {
        reply.set_ok(false);
        reply.set_error("no sweep '" + req.cancel().sweep_id() + "'");
        break;
      }
      if (s->running()) {
        s->row.state = "cancelled";
        s->row.finished_ms = clock_->WallMs();
        for (size_t ji : s->pending) s->jobs[ji].queued = false;
        s->pending.clear();
        for (auto& [wid, w] : workers_) {
          for (auto it = w.in_flight.begin(); it != w.in_flight.end();) {
            if (sweeps_[it->first].get() == s) {
              s->jobs[it->second].worker = 0;
              it = w.in_flight.erase(it);
            } else {
              ++it;
            }
          }
        }
        s->in_flight = 0;
        if (Status st = store_->SetSweepState(s->row.sweep_id, "cancelled", s->row.finished_ms);
            !st.ok()) {
          SetStoreError(st);
        }
        PublishSweep(*s, true);
        spdlog::info("sweep {} cancelled", s->row.sweep_id);
      }
      *reply.add_sweeps() = StatusOf(*s);
      break;
    }
    case perch::v1::ClientRequest::kWorkers: {
      const int64_t now = clock_->NowMs();
      for (const auto& [id, w] : workers_) {
        if (!w.alive) continue;
        auto* info = reply.add_workers();
        *info->mutable_status() = w.status;
        info->set_jobs_in_flight(static_cast<int32_t>(w.in_flight.size()));
        info->set_seconds_since_heard((now - w.last_heard_ms) / 1000.0);
      }
      break;
    }
    default:
      reply.set_ok(false);
      reply.set_error("empty request");
  }
  return reply;
}

}  // namespace perch::service
