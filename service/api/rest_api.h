// The REST API (/api/v1/, service/api/openapi.yaml), its server-sent events and the
// dashboard page (/) over an ApiSource: the coordinator's (perch-coordinator --api-port)
// or envelope directories' (perch serve). API.md says what each endpoint does.
//
// Reads are open to whoever can reach the port (127.0.0.1 by default); submit and cancel
// need `Authorization: Bearer TOKEN` (401 otherwise, nothing changes) and are refused on a
// read-only source (405). Bodies above ApiOptions::max_body_bytes get 413.
//
// Thread-safety: handlers run on the server's threads; the source is thread-safe.
#pragma once

#include <httplib.h>

#include <atomic>
#include <memory>
#include <string>

#include "common/util/status.h"
#include "service/api/api_source.h"

namespace perch::api {

struct ApiOptions {
  std::string token;                // bearer token for writes (empty: writes refused)
  size_t max_body_bytes = 1 << 20;  // a submitted sweep file (1 MiB)
  int max_event_streams = 64;       // concurrent /events connections
  int keepalive_s = 15;             // an SSE comment line this often while nothing changes
};

class RestApi {
 public:
  RestApi(ApiSource* source, ApiOptions options);
  ~RestApi();

  /// Registers every route on `server` (and its thread pool, payload limit, error pages).
  void Register(httplib::Server& server);
  /// Ends open event streams (call before server.stop()).
  void Stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A plain HTTP server, or HTTPS when `cert` and `key` (PEM files) are given.
StatusOr<std::unique_ptr<httplib::Server>> MakeHttpServer(const std::string& cert,
                                                          const std::string& key);

/// The dashboard page and the OpenAPI document compiled into the binary.
const char* DashboardHtml();
const char* OpenApiYaml();

}  // namespace perch::api
