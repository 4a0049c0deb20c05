// roar-server: the ROAR knowledge service.
#include <signal.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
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
  int db_connections = static_cast<int>(options.db_connections);
  int max_batch = static_cast<int>(options.max_batch);
  int change_log = static_cast<int>(options.change_log_capacity);
  std::string replication_password_file;
  std::string pg_log;
  std::string learners = "ha";
  int64_t retrain_after_observations =
      static_cast<int64_t>(options.learning.retrain_after_observations);
  int64_t retrain_after_s = options.learning.retrain_after.count();
  int64_t predictions_per_object = static_cast<int64_t>(options.learning.predictions_per_object);
  int64_t model_retention = static_cast<int64_t>(options.learning.model_retention);
  roar::cli::ArgParser args("roar-server", "[options]",
                            "Serves ROAR's affordance knowledge over gRPC, backed by PostgreSQL.\n"
                            "Without --db it runs its own PostgreSQL cluster in --data-dir.");
  args.Option("listen", &options.listen, "ADDR", "gRPC listening address (host:port)")
      .Option("db", &options.db, "URI",
              "external PostgreSQL (libpq URI or connection string); absent: embedded cluster")
      .Option("data-dir", &data_dir, "DIR", "data directory of the embedded cluster")
      .Option("site", &options.site, "NAME", "this site's name, carried by every local observation")
      .Option("db-connections", &db_connections, "N",
              "database connections for writes and administration")
      .Option("max-batch", &max_batch, "N",
              "most observations per Observe, cells per ScoreRelations, scene objects per "
              "FindSubstitutes")
      .Option("change-log", &change_log, "N", "changes kept for resuming WatchAffordances")
      .Option("replication-password-file", &replication_password_file, "FILE",
              "password of the role roar_replication that peer sites connect as (first line of "
              "FILE; or $ROAR_REPLICATION_PASSWORD)")
      .Option("pg-port", &options.pg_port, "PORT",
              "TCP port of the embedded cluster for peer sites (0: unix socket only)")
      .Option("pg-listen", &options.pg_listen, "ADDR",
              "address the embedded cluster listens on with --pg-port")
      .Option("pg-log", &pg_log, "FILE",
              "with --db: the PostgreSQL server log, read for the errors of subscriptions to peers")
      .Option("learners", &learners, "off|ha|mmr|both",
              "learners of the background training (both: one job each; the better is promoted)")
      .Option("retrain-after-observations", &retrain_after_observations, "N",
              "retrain after N new evidence notifications (one per transaction and object; 0: "
              "never)")
      .Option("retrain-after", &retrain_after_s, "SECONDS",
              "retrain this long after the last training when new evidence arrived (0: never)")
      .Option("prediction-floor", &options.learning.prediction_floor, "X",
              "store predictions with confidence >= X (of cells predicted to hold)")
      .Option("predictions-per-object", &predictions_per_object, "N",
              "store at most N predictions per object, best first")
      .Option("model-retention", &model_retention, "N",
              "keep the predictions of the N newest models (and of the active one)")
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
  options.pg_log = pg_log;
  if (db_connections < 1 || max_batch < 1 || change_log < 1) {
    std::cerr << "roar-server: --db-connections, --max-batch and --change-log must be at least 1\n";
    return roar::cli::kExitUsage;
  }
  if (learners == "off") {
    options.learning.learners.clear();
  } else if (learners == "both") {
    options.learning.learners = {"ha", "mmr"};
  } else if (learners == "ha" || learners == "mmr") {
    options.learning.learners = {learners};
  } else {
    std::cerr << "roar-server: --learners '" << learners << "' is not off, ha, mmr or both\n";
    return roar::cli::kExitUsage;
  }
  if (retrain_after_observations < 0 || retrain_after_s < 0 || predictions_per_object < 1 ||
      model_retention < 1 || !(options.learning.prediction_floor >= 0) ||
      options.learning.prediction_floor > 1) {
    std::cerr << "roar-server: --retrain-after-observations and --retrain-after must be >= 0, "
                 "--predictions-per-object and --model-retention >= 1, --prediction-floor in "
                 "[0, 1]\n";
    return roar::cli::kExitUsage;
  }
  options.learning.retrain_after_observations = static_cast<uint64_t>(retrain_after_observations);
  options.learning.retrain_after = std::chrono::seconds(retrain_after_s);
  options.learning.predictions_per_object = static_cast<size_t>(predictions_per_object);
  options.learning.model_retention = static_cast<size_t>(model_retention);
  options.db_connections = static_cast<size_t>(db_connections);
  options.max_batch = static_cast<size_t>(max_batch);
  options.change_log_capacity = static_cast<size_t>(change_log);
  if (!replication_password_file.empty()) {
    std::ifstream in(replication_password_file);
    if (!in || !std::getline(in, options.replication_password) ||
        options.replication_password.empty()) {
      std::cerr << "roar-server: cannot read a password from '" << replication_password_file
                << "'\n";
      return roar::cli::kExitUsage;
    }
  } else if (const char* env = std::getenv("ROAR_REPLICATION_PASSWORD"); env != nullptr) {
    options.replication_password = env;
  }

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
