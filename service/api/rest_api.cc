#include "service/api/rest_api.h"

#include <google/protobuf/util/json_util.h>

#include <chrono>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "api_assets.h"  // generated: kDashboardHtml, kOpenApiYaml
#include "service/api/api_token.h"
#include "worker/sim/outcome.h"

namespace perch::api {

const char* DashboardHtml() { return kDashboardHtml; }
const char* OpenApiYaml() { return kOpenApiYaml; }

namespace {

using Json = nlohmann::ordered_json;

const char* kJson = "application/json";

void SendJson(httplib::Response& res, int code, const Json& j) {
  res.status = code;
  res.set_content(j.dump() + "\n", kJson);
}

void SendError(httplib::Response& res, int code, const std::string& message) {
  SendJson(res, code, Json{{"error", message}, {"status", code}});
}

// The HTTP code of a failed source call.
int CodeOf(const Status& st) {
  switch (st.code()) {
    case Status::Code::kNotFound:
      return 404;
    case Status::Code::kInvalidArgument:
    case Status::Code::kFailedPrecondition:
      return 400;
    case Status::Code::kUnavailable:
      return 503;
    default:
      return 500;
  }
}

void SendStatus(httplib::Response& res, const Status& st) {
  SendError(res, CodeOf(st), st.message());
}

std::string IsoTime(int64_t unix_ms) {
  if (unix_ms <= 0) return "";
  const std::time_t t = static_cast<std::time_t>(unix_ms / 1000);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[40];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  char out[48];
  std::snprintf(out, sizeof out, "%s.%03dZ", buf, static_cast<int>(unix_ms % 1000));
  return out;
}

Json StatusJson(const perch::v1::SweepStatus& s) {
  const bool running = s.state() == "running";
  const double rate = s.trajectories_per_second();
  const uint64_t left = s.trajectories_total() > s.trajectories_done()
                            ? s.trajectories_total() - s.trajectories_done()
                            : 0;
  Json by_outcome = Json::object();
  for (int i = 0; i < sim::kNumOutcomes; ++i) {
    by_outcome[std::string(sim::OutcomeName(sim::kAllOutcomes[i]))] =
        i < s.by_outcome_size() ? s.by_outcome(i) : 0;
  }
  return Json{{"sweep_id", s.sweep_id()},
              {"name", s.name()},
              {"state", s.state()},
              {"submitter", s.submitter()},
              {"error", s.error()},
              {"trajectories_total", s.trajectories_total()},
              {"trajectories_done", s.trajectories_done()},
              {"progress", s.trajectories_total() ? static_cast<double>(s.trajectories_done()) /
                                                        static_cast<double>(s.trajectories_total())
                                                  : 0.0},
              {"jobs_total", s.jobs_total()},
              {"jobs_done", s.jobs_done()},
              {"jobs_running", s.jobs_running()},
              {"by_outcome", by_outcome},
              {"trajectories_per_second", rate},
              {"eta_s", running && rate > 0 ? Json(static_cast<double>(left) / rate) : Json()},
              {"elapsed_s", s.elapsed_s()},
              {"submitted", IsoTime(s.submitted_unix_ms())},
              {"finished", IsoTime(s.finished_unix_ms())},
              {"submitted_unix_ms", s.submitted_unix_ms()},
              {"finished_unix_ms", s.finished_unix_ms()}};
}

Json WorkerJson(const perch::v1::WorkerInfo& w) {
  const auto& s = w.status();
  char id[17];
  std::snprintf(id, sizeof id, "%016llx", static_cast<unsigned long long>(s.worker_id()));
  return Json{{"worker_id", id},
              {"name", s.name()},
              {"host", s.host()},
              {"version", s.version()},
              {"threads", s.threads()},
              {"queued", s.queued()},
              {"jobs_in_flight", w.jobs_in_flight()},
              {"jobs_done", s.jobs_done()},
              {"trajectories_done", s.trajectories_done()},
              {"trajectories_per_second", s.trajectories_per_second()},
              {"seconds_since_heard", w.seconds_since_heard()},
              // Workers report every 0.5 s; one silent for 1.5 s is late (3 s: lost).
              {"healthy", w.seconds_since_heard() < 1.5}};
}

Json CellsJson(const std::vector<std::pair<uint32_t, envelope::CellStats>>& cells) {
  Json out = Json::array();
  for (const auto& [index, stats] : cells) {
    Json c = Json{{"cell", index}};
    c.update(envelope::CellJson(stats));
    out.push_back(std::move(c));
  }
  return out;
}

std::string ContentTypeOf(const std::string& name) {
  if (name.size() >= 4 && name.compare(name.size() - 4, 4, ".csv") == 0)
    return "text/csv; charset=utf-8";
  if (name.size() >= 5 && name.compare(name.size() - 5, 5, ".json") == 0) return kJson;
  if (name.size() >= 4 && name.compare(name.size() - 4, 4, ".svg") == 0) return "image/svg+xml";
  if (name.size() >= 4 && name.compare(name.size() - 4, 4, ".png") == 0) return "image/png";
  return "application/octet-stream";
}

}  // namespace

struct RestApi::Impl {
  ApiSource* source;
  ApiOptions options;
  std::atomic<bool> stopping{false};
  std::atomic<int> streams{0};

  // Writes need the token; a read-only source refuses them.
  bool MayWrite(const httplib::Request& req, httplib::Response& res) {
    if (source->read_only()) {
      res.set_header("Allow", "GET");
      SendError(res, 405,
                "this server is read-only (perch serve shows envelope directories); submit and "
                "cancel on a coordinator");
      return false;
    }
    if (!BearerMatches(req.get_header_value("Authorization"), options.token)) {
      res.set_header("WWW-Authenticate", "Bearer realm=\"perch\"");
      SendError(res, 401,
                "this request changes state and needs 'Authorization: Bearer TOKEN' (the token "
                "perch-coordinator printed at its first start, stored in its --api-token-file, "
                "by default DB.api-token)");
      return false;
    }
    return true;
  }

  void Submit(const httplib::Request& req, httplib::Response& res) {
    if (!MayWrite(req, res)) return;
    const std::string type = req.get_header_value("Content-Type");
    if (req.body.empty()) {
      SendError(res, 400, "empty body: send the sweep file (YAML or JSON) as the request body");
      return;
    }
    if (type.find("json") != std::string::npos) {
      try {
        nlohmann::json parsed = nlohmann::json::parse(req.body);
        (void)parsed;
      } catch (const nlohmann::json::exception& e) {
        SendError(
            res, 400,
            std::string("request body: not valid JSON (Content-Type says JSON): ") + e.what());
        return;
      }
    }
    std::string name = req.has_param("filename") ? req.get_param_value("filename") : "";
    if (name.empty()) name = type.find("json") != std::string::npos ? "sweep.json" : "sweep.yaml";
    std::string submitter = req.get_header_value("X-Perch-Submitter");
    if (submitter.empty()) submitter = "rest-api@" + req.remote_addr;
    auto id = source->Submit(req.body, name, submitter);
    if (!id.ok()) return SendStatus(res, id.status());
    res.set_header("Location", "/api/v1/sweeps/" + *id);
    SendJson(res, 201, Json{{"sweep_id", *id}});
  }

  void Cancel(const httplib::Request& req, httplib::Response& res) {
    if (!MayWrite(req, res)) return;
    auto st = source->Cancel(req.matches[1]);
    if (!st.ok()) return SendStatus(res, st.status());
    SendJson(res, 200, StatusJson(*st));
  }

  void Sweep(const httplib::Request& req, httplib::Response& res) {
    auto v = source->GetSweep(req.matches[1]);
    if (!v.ok()) return SendStatus(res, v.status());
    Json j = StatusJson(v->status);
    std::string spec_json;
    google::protobuf::util::JsonPrintOptions po;
    po.preserve_proto_field_names = true;
    // The resolved models are long and not what a dashboard shows: the spec as submitted.
    perch::v1::SweepSpec spec = v->spec;
    for (auto& c : *spec.mutable_configurations()) c.clear_resolved_model();
    (void)google::protobuf::util::MessageToJsonString(spec, &spec_json, po);
    j["spec"] = Json::parse(spec_json.empty() ? "{}" : spec_json);
    j["samples_per_cell"] = v->envelope.planned_per_cell;
    j["num_cells"] = v->envelope.cells.size();
    uint64_t cells_done = 0, cells_started = 0;
    for (const auto& c : v->envelope.cells) {
      cells_started += c.n > 0;
      cells_done += c.n >= v->envelope.planned_per_cell;
    }
    j["cells_started"] = cells_started;
    j["cells_complete"] = cells_done;
    j["complete"] = v->envelope.complete;
    j["panels"] = Json::array();
    for (const auto& p : v->envelope.panels) j["panels"].push_back(envelope::PanelJson(p));
    // Adaptive sweeps: the refined points (envelope.json's adaptive.refined), drawn over
    // the grid at their own size like envelope.png.
    j["adaptive"] = v->envelope.adaptive;
    j["refined"] = Json::array();
    for (const auto& c : v->envelope.refined) j["refined"].push_back(envelope::CellJson(c));
    j["cursor"] = v->cursor;
    j["envelope"] = Json{{"csv", "envelope.csv"},
                         {"json", "envelope.json"},
                         {"svg", "envelope.svg"},
                         {"png", "envelope.png"},
                         {"csv_metadata", "envelope.csv-metadata.json"}};
    SendJson(res, 200, j);
  }

  void Events(const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    uint64_t after = 0;
    // EventSource resends the last id it saw on reconnect; ?after= for other clients.
    std::string last = req.get_header_value("Last-Event-ID");
    if (last.empty() && req.has_param("after")) last = req.get_param_value("after");
    if (!last.empty()) {
      char* end = nullptr;
      after = std::strtoull(last.c_str(), &end, 10);
      if (end == last.c_str() || *end != '\0') {
        return SendError(res, 400, "Last-Event-ID / after: '" + last + "' is not an event id");
      }
    }
    auto first = source->GetStatus(id);
    if (!first.ok()) return SendStatus(res, first.status());
    if (streams.load() >= options.max_event_streams) {
      return SendError(res, 503, "too many event streams open; close some dashboards");
    }
    struct Stream {
      uint64_t cursor = 0;
      uint64_t generation = 0;
      std::string last_progress;
      int64_t last_write_ms = 0;
    };
    auto stream = std::make_shared<Stream>();
    stream->cursor = after;
    ++streams;
    res.set_header("Cache-Control", "no-cache");
    res.set_header("X-Accel-Buffering", "no");  // nginx: do not buffer the stream
    res.set_chunked_content_provider(
        "text/event-stream",
        [this, id, stream](size_t, httplib::DataSink& sink) {
          auto now_ms = [] {
            return std::chrono::duration_cast<std::chrono::milliseconds>(
                       std::chrono::steady_clock::now().time_since_epoch())
                .count();
          };
          auto write = [&](const std::string& text) {
            stream->last_write_ms = now_ms();
            return sink.write(text.data(), text.size());
          };
          if (stopping.load()) {
            sink.done();
            return true;
          }
          // The status is read before the cells: the coordinator answers it between steps,
          // after their commit, so when it says the sweep is over, every result is already
          // in the database and the cells read below include the last ones.
          auto st = source->GetStatus(id);
          if (!st.ok()) return false;
          // Cells (each batch with the position to resume from), then progress.
          for (;;) {
            auto ch = source->Changes(id, stream->cursor);
            if (!ch.ok()) {
              write("event: error\ndata: " + Json{{"error", ch.status().message()}}.dump() +
                    "\n\n");
              return false;
            }
            if (!ch->cells.empty() || ch->cursor != stream->cursor) {
              stream->cursor = ch->cursor;
              const std::string text =
                  "id: " + std::to_string(ch->cursor) +
                  "\nevent: cells\ndata: " + Json{{"cells", CellsJson(ch->cells)}}.dump() + "\n\n";
              if (!write(text)) return false;
            }
            if (!ch->more) break;
          }
          const std::string progress = StatusJson(*st).dump();
          if (progress != stream->last_progress) {
            stream->last_progress = progress;
            if (!write("event: progress\ndata: " + progress + "\n\n")) return false;
          }
          if (st->state() != "running") {
            // Everything stored was sent above: the sweep is over.
            write("event: end\ndata: " + progress + "\n\n");
            sink.done();
            return true;
          }
          stream->generation = source->WaitForChange(stream->generation, 1000);
          if (now_ms() - stream->last_write_ms > options.keepalive_s * 1000) {
            if (!write(": keep-alive\n\n")) return false;
          }
          return sink.is_writable();
        },
        [this](bool) { --streams; });
  }

  // The page's global feed (GET /api/v1/events): `sweeps` (the first event every sweep,
  // then only the sweeps whose status changed) and `workers` (the alive workers, when they
  // changed), each at most every `min_interval_ms`; nothing for the page to poll.
  void Feed(const httplib::Request&, httplib::Response& res) {
    if (streams.load() >= options.max_event_streams) {
      return SendError(res, 503, "too many event streams open; close some dashboards");
    }
    struct State {
      std::map<std::string, std::string> sweeps;  // sweep id -> status JSON last sent
      std::string workers;
      bool first = true;
      uint64_t generation = 0;
      int64_t last_sweeps_ms = 0, last_workers_ms = 0, last_write_ms = 0;
    };
    auto state = std::make_shared<State>();
    ++streams;
    res.set_header("Cache-Control", "no-cache");
    res.set_header("X-Accel-Buffering", "no");
    res.set_chunked_content_provider(
        "text/event-stream",
        [this, state](size_t, httplib::DataSink& sink) {
          constexpr int64_t kMinIntervalMs = 500;
          auto now_ms = [] {
            return std::chrono::duration_cast<std::chrono::milliseconds>(
                       std::chrono::steady_clock::now().time_since_epoch())
                .count();
          };
          auto write = [&](const std::string& text) {
            state->last_write_ms = now_ms();
            return sink.write(text.data(), text.size());
          };
          if (stopping.load()) {
            sink.done();
            return true;
          }
          const int64_t now = now_ms();
          if (state->first || now - state->last_sweeps_ms >= kMinIntervalMs) {
            auto list = source->ListSweeps();
            if (!list.ok()) return false;
            Json changed = Json::array();
            for (const auto& st : *list) {
              Json j = StatusJson(st);
              std::string text = j.dump();
              std::string& last = state->sweeps[st.sweep_id()];
              if (text == last) continue;
              last = std::move(text);
              changed.push_back(std::move(j));
            }
            if (state->first || !changed.empty()) {
              state->last_sweeps_ms = now;
              if (!write("event: sweeps\ndata: " + Json{{"sweeps", changed}}.dump() + "\n\n")) {
                return false;
              }
            }
          }
          if (state->first || now - state->last_workers_ms >= 2 * kMinIntervalMs) {
            auto list = source->Workers();
            if (!list.ok()) return false;
            Json j = Json::array();
            for (const auto& w : *list) j.push_back(WorkerJson(w));
            std::string text = Json{{"workers", j}}.dump();
            if (state->first || text != state->workers) {
              state->last_workers_ms = now;
              state->workers = text;
              if (!write("event: workers\ndata: " + text + "\n\n")) return false;
            }
          }
          state->first = false;
          state->generation = source->WaitForChange(state->generation, 1000);
          if (now_ms() - state->last_write_ms > options.keepalive_s * 1000) {
            if (!write(": keep-alive\n\n")) return false;
          }
          return sink.is_writable();
        },
        [this](bool) { --streams; });
  }

  void Register(httplib::Server& server) {
    server.set_payload_max_length(options.max_body_bytes);
    // SSE streams hold a thread each: more than httplib's default 8.
    const int threads = options.max_event_streams + 8;
    server.new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
    server.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
      if (!res.body.empty()) return;
      if (res.status == 413) {
        return SendError(res, 413, "request body too large");
      }
      if (res.status == 404) {
        return SendError(res, 404,
                         "no such endpoint: " + req.method + " " + req.path +
                             " (GET /api/v1/openapi.yaml lists them)");
      }
      SendError(res, res.status, "HTTP " + std::to_string(res.status));
    });
    server.set_exception_handler(
        [](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
          std::string what = "internal error";
          try {
            if (ep) std::rethrow_exception(ep);
          } catch (const std::exception& e) {
            what = std::string("internal error: ") + e.what();
          } catch (...) {
          }
          SendError(res, 500, what);
        });

    server.Get("/", [](const httplib::Request&, httplib::Response& res) {
      res.set_header("Cache-Control", "no-cache");
      res.set_content(kDashboardHtml, "text/html; charset=utf-8");
    });
    server.Get("/api/v1", [this](const httplib::Request&, httplib::Response& res) {
      SendJson(res, 200,
               Json{{"api", "perch"},
                    {"version", 1},
                    {"source", source->kind()},
                    {"read_only", source->read_only()}});
    });
    server.Get("/api/v1/openapi.yaml", [](const httplib::Request&, httplib::Response& res) {
      res.set_content(kOpenApiYaml, "application/yaml");
    });
    server.Get("/api/v1/sweeps", [this](const httplib::Request&, httplib::Response& res) {
      auto list = source->ListSweeps();
      if (!list.ok()) return SendStatus(res, list.status());
      Json j = Json::array();
      for (const auto& s : *list) j.push_back(StatusJson(s));
      SendJson(res, 200, Json{{"sweeps", j}});
    });
    server.Post("/api/v1/sweeps",
                [this](const httplib::Request& req, httplib::Response& res) { Submit(req, res); });
    server.Get(R"(/api/v1/sweeps/([^/]+))",
               [this](const httplib::Request& req, httplib::Response& res) { Sweep(req, res); });
    server.Post(R"(/api/v1/sweeps/([^/]+)/cancel)",
                [this](const httplib::Request& req, httplib::Response& res) { Cancel(req, res); });
    server.Get(R"(/api/v1/sweeps/([^/]+)/events)",
               [this](const httplib::Request& req, httplib::Response& res) { Events(req, res); });
    server.Get(R"(/api/v1/sweeps/([^/]+)/(envelope[a-z.-]*))",
               [this](const httplib::Request& req, httplib::Response& res) {
                 const std::string name = req.matches[2];
                 auto bytes = source->EnvelopeFile(req.matches[1], name);
                 if (!bytes.ok()) return SendStatus(res, bytes.status());
                 res.set_header("Content-Disposition", "inline; filename=\"" + name + "\"");
                 res.set_content(*bytes, ContentTypeOf(name).c_str());
               });
    server.Get("/api/v1/events",
               [this](const httplib::Request& req, httplib::Response& res) { Feed(req, res); });
    server.Get("/api/v1/workers", [this](const httplib::Request&, httplib::Response& res) {
      auto list = source->Workers();
      if (!list.ok()) return SendStatus(res, list.status());
      Json j = Json::array();
      for (const auto& w : *list) j.push_back(WorkerJson(w));
      SendJson(res, 200, Json{{"workers", j}});
    });

    // Wrong methods on known paths: 405 with the allowed ones (not httplib's 404).
    struct Route {
      const char* pattern;
      const char* allow;
    };
    static const Route kRoutes[] = {{"/", "GET"},
                                    {"/api/v1", "GET"},
                                    {"/api/v1/openapi.yaml", "GET"},
                                    {"/api/v1/sweeps", "GET, POST"},
                                    {R"(/api/v1/sweeps/([^/]+))", "GET"},
                                    {R"(/api/v1/sweeps/([^/]+)/cancel)", "POST"},
                                    {R"(/api/v1/sweeps/([^/]+)/events)", "GET"},
                                    {R"(/api/v1/sweeps/([^/]+)/(envelope[a-z.-]*))", "GET"},
                                    {"/api/v1/workers", "GET"},
                                    {"/api/v1/events", "GET"}};
    for (const Route& r : kRoutes) {
      const std::string allow = r.allow;
      auto refuse = [allow](const httplib::Request& req, httplib::Response& res) {
        res.set_header("Allow", allow);
        SendError(res, 405, req.method + " is not allowed here (allowed: " + allow + ")");
      };
      if (allow.find("POST") == std::string::npos) server.Post(r.pattern, refuse);
      if (allow.find("GET") == std::string::npos) server.Get(r.pattern, refuse);
      server.Put(r.pattern, refuse);
      server.Delete(r.pattern, refuse);
      server.Patch(r.pattern, refuse);
    }
  }
};

RestApi::RestApi(ApiSource* source, ApiOptions options) : impl_(new Impl) {
  impl_->source = source;
  impl_->options = std::move(options);
}

RestApi::~RestApi() = default;

void RestApi::Register(httplib::Server& server) { impl_->Register(server); }

void RestApi::Stop() { impl_->stopping = true; }

StatusOr<std::unique_ptr<httplib::Server>> MakeHttpServer(const std::string& cert,
                                                          const std::string& key) {
  if (cert.empty() != key.empty()) {
    return Status::InvalidArgument(
        "--api-cert and --api-key go together (PEM certificate and key)");
  }
  if (cert.empty()) return std::unique_ptr<httplib::Server>(new httplib::Server());
#ifdef CPPHTTPLIB_OPENSSL_SUPPORT
  auto server = std::make_unique<httplib::SSLServer>(cert.c_str(), key.c_str());
  if (!server->is_valid()) {
    return Status::InvalidArgument(cert + ", " + key +
                                   ": cannot load the TLS certificate and key (PEM files, the key "
                                   "unencrypted and matching the certificate)");
  }
  return std::unique_ptr<httplib::Server>(std::move(server));
#else
  return Status::InvalidArgument("this build has no TLS support (cpp-httplib without OpenSSL)");
#endif
}

}  // namespace perch::api
