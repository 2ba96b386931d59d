#include "client/cli/serve_command.h"

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <memory>
#include <thread>

#include "service/api/directory_source.h"
#include "service/api/rest_api.h"

namespace perch::cli {
namespace {

std::atomic<bool> g_serve_stop{false};
void OnServeSignal(int) { g_serve_stop = true; }

}  // namespace

void AddServeCommand(CLI::App& app, int* exit_code) {
  struct Options {
    std::vector<std::string> dirs;
    std::string address = "127.0.0.1";
    int port = 8765;
    std::string cert, key;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "serve", "Serve the dashboard and a read-only REST API over envelope directories");
  cmd->add_option("dirs", o->dirs, "directories written by perch run --out")->required();
  cmd->add_option("--address", o->address,
                  "address to listen on (127.0.0.1: this machine only; 0.0.0.0 shares it)")
      ->capture_default_str();
  cmd->add_option("--port", o->port, "TCP port (0: any free port, printed)")->capture_default_str();
  cmd->add_option("--cert", o->cert, "TLS certificate (PEM): serve HTTPS");
  cmd->add_option("--key", o->key, "TLS private key (PEM) of --cert");
  cmd->callback([o, exit_code] {
    auto source = api::DirectorySource::Open(o->dirs);
    if (!source.ok()) {
      std::fprintf(stderr, "perch serve: %s\n", source.status().message().c_str());
      *exit_code = 2;
      return;
    }
    auto server = api::MakeHttpServer(o->cert, o->key);
    if (!server.ok()) {
      std::fprintf(stderr, "perch serve: %s\n", server.status().message().c_str());
      *exit_code = 2;
      return;
    }
    api::RestApi rest(source->get(), api::ApiOptions{});
    rest.Register(**server);
    int port = o->port;
    if (port == 0) {
      port = (*server)->bind_to_any_port(o->address.c_str());
    } else if (!(*server)->bind_to_port(o->address.c_str(), port)) {
      port = -1;
    }
    if (port <= 0) {
      std::fprintf(stderr, "perch serve: cannot listen on %s:%d (in use? try --port 0)\n",
                   o->address.c_str(), o->port);
      *exit_code = 1;
      return;
    }
    std::signal(SIGINT, OnServeSignal);
    std::signal(SIGTERM, OnServeSignal);
    std::thread listener([&] { (*server)->listen_after_bind(); });
    std::printf("perch serve: %s://%s:%d/ (read-only: %zu sweep%s:",
                o->cert.empty() ? "http" : "https", o->address.c_str(), port,
                (*source)->sweeps().size(), (*source)->sweeps().size() == 1 ? "" : "s");
    for (const auto& [id, dir] : (*source)->sweeps()) std::printf(" %s", id.c_str());
    std::printf("); Ctrl-C stops\n");
    std::fflush(stdout);
    while (!g_serve_stop.load()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    rest.Stop();
    (*server)->stop();
    listener.join();
    *exit_code = 0;
  });
}

}  // namespace perch::cli
