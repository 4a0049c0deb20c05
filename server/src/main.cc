// roar-server: the ROAR knowledge service.
#include <signal.h>

#include <cstdio>
#include <iostream>

#include "roar/common/args.h"
#include "roar/common/log.h"
#include "roar/server/embedded_postgres.h"
#include "roar/server/server.h"

int main(int argc, char** argv) {
  // Block the stop signals in every thread; main waits for them with sigwait.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  roar::server::ServerOptions options;
  std::string data_dir = roar::server::DefaultDataDir().string();
  bool version = false;
  roar::cli::ArgParser args("roar-server", "[options]",
                            "Serves ROAR's affordance knowledge over gRPC, backed by PostgreSQL.\n"
                            "Without --db it runs its own PostgreSQL cluster in --data-dir.");
  args.Option("listen", &options.listen, "ADDR", "gRPC listening address (host:port)")
      .Option("db", &options.db, "URI",
              "external PostgreSQL (libpq URI or connection string); absent: embedded cluster")
      .Option("data-dir", &data_dir, "DIR", "data directory of the embedded cluster")
      .Option("site", &options.site, "NAME", "this site's name, carried by every local observation")
      .Flag("version", &version, "print the version and exit");
  auto parsed = args.Parse(argc, argv);
  if (!parsed.ok()) {
    std::cerr << "roar-server: " << parsed.status().message() << "\n";
    return roar::cli::kExitUsage;
  }
  if (parsed->help) {
    std::cout << args.Help();
    return roar::cli::kExitOk;
  }
  if (version) {
    std::cout << "roar-server " << roar::server::Version() << "\n";
    return roar::cli::kExitOk;
  }
  options.data_dir = data_dir;

  auto server = roar::server::Server::Start(options);
  if (!server.ok()) {
    roar::log::Error("server_start_failed").Kv("error", server.status().ToString());
    std::cerr << "roar-server: " << server.status().message() << "\n";
    return roar::cli::kExitFailure;
  }
  int sig = 0;
  sigwait(&stop_signals, &sig);
  roar::log::Info("server_stopping").Kv("signal", sig == SIGINT ? "SIGINT" : "SIGTERM");
  (*server)->Shutdown();
  return roar::cli::kExitOk;
}
