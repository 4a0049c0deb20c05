// roar-server: the ROAR knowledge service.
#include <signal.h>

#include <cstdlib>
#include <iostream>
#include <string>

#include "absl/strings/str_join.h"
#include "roar/common/args.h"
#include "roar/common/command.h"
#include "roar/common/log.h"
#include "roar/learners/learner.h"
#include "roar/server/embedded_postgres.h"
#include "roar/server/options.h"
#include "roar/server/server.h"

int main(int argc, char** argv) {
  // Block the stop signals in every thread; main waits for them with sigwait.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  roar::server::ServerSettings settings;
  roar::server::ServerOptions& options = settings.options;
  settings.data_dir = roar::server::DefaultDataDir().string();
  std::string config_file;
  bool version = false;
  bool check_config = false;
  bool print_config = false;
  const std::string learner_names = absl::StrJoin(roar::learners::LearnerNames(), "|");
  roar::cli::ArgParser args("roar-server", "[options]",
                            "Serves ROAR's affordance knowledge over gRPC, backed by PostgreSQL.\n"
                            "Without --db it runs its own PostgreSQL cluster in --data-dir.");
  args.ConfigFile("config", &config_file,
                  "configuration file of `option = value` lines (see --print-config); flags "
                  "override it")
      .Option("listen", &options.listen, "ADDR", "gRPC listening address (host:port)")
      .Option("db", &options.db, "URI",
              "external PostgreSQL (libpq URI or connection string); absent: embedded cluster")
      .Flag("db-duty-logins", &options.db_duty_logins,
            "with --db: the read model, the write pool and administration log in as roar_reader, "
            "roar_writer and roar_admin (the embedded cluster always does)")
      .Option("data-dir", &settings.data_dir, "DIR", "data directory of the embedded cluster")
      .Option("site", &options.site, "NAME", "this site's name, carried by every local observation")
      .Option("db-connections", &settings.db_connections, "N",
              "database connections for writes and administration")
      .Option("write-retry", &settings.write_retry_seconds, "SECONDS",
              "how long an Observe keeps trying while the database cannot be reached (a restart "
              "after a crash) before UNAVAILABLE; never past the call's deadline (0: at once)")
      .Option("max-batch", &settings.max_batch, "N",
              "most observations per Observe, cells per ScoreRelations, scene objects per "
              "FindSubstitutes")
      .Option("change-log", &settings.change_log, "N", "changes kept for resuming WatchAffordances")
      .Option("max-streams", &settings.max_streams, "N",
              "most open streams (WatchAffordances and Health/Watch together)")
      .Option("replication-password-file", &settings.replication_password_file, "FILE",
              "password of the role roar_replication that peer sites connect as (first line of "
              "FILE; or $ROAR_REPLICATION_PASSWORD)")
      .Option("pg-port", &options.pg_port, "PORT",
              "TCP port of the embedded cluster for peer sites (0: unix socket only)")
      .Option("pg-listen", &options.pg_listen, "ADDR",
              "address the embedded cluster listens on with --pg-port")
      .Option("pg-log", &settings.pg_log, "FILE",
              "with --db: the PostgreSQL server log, read for the errors of subscriptions to peers")
      .Option("learners", &settings.learners, "off|" + learner_names + "|both",
              "learners of the background training (both: every learner, one job each; the "
              "better is promoted)")
      .Option("retrain-after-observations", &settings.retrain_after_observations, "N",
              "retrain after N new evidence notifications (one per transaction and cell, or "
              "object for a statement of over 10,000 rows; 0: never)")
      .Option("retrain-settle", &settings.retrain_settle_seconds, "SECONDS",
              "once --retrain-after-observations is reached, start the job when no evidence "
              "arrived for this long (a burst ends first; 0: at once)")
      .Option("retrain-settle-max", &settings.retrain_settle_max_seconds, "SECONDS",
              "start it at the latest this long after --retrain-after-observations was reached, "
              "even while evidence keeps arriving")
      .Option("retrain-after", &settings.retrain_after_seconds, "SECONDS",
              "retrain this long after the last training when new evidence arrived (0: never)")
      .Option("prediction-floor", &options.learning.prediction_floor, "X",
              "store predictions with confidence >= X (of cells predicted to hold)")
      .Option("prediction-min-score", &options.learning.prediction_min_score, "P",
              "store predictions with calibrated probability >= P (below 0.5: candidates, "
              "served only to reads that ask for them)")
      .Option("predictions-per-object", &settings.predictions_per_object, "N",
              "store at most N predictions per object, best first")
      .Option("model-retention", &settings.model_retention, "N",
              "keep the predictions of the N newest models (and of the active one)")
      .Option("training-time-limit", &settings.training_time_limit_seconds, "SECONDS",
              "stop a training job that runs longer and mark it failed (0: no limit)")
      .Option("training-cpus", &options.learning.training_cpus, "auto|all|LIST",
              "processors the training work (worker, thread, database backend) may run on: auto "
              "= all but the lowest-numbered when there are two or more, so that serving keeps "
              "one; all; or a list such as 1,3-5")
      .Option("lexicon", &settings.lexicon, "wordnet|off|auto",
              "objects ROAR has never observed: inferred from the nearest known objects in "
              "WordNet (wordnet; its files must be installed: package wordnet-base), NOT_FOUND "
              "(off), or wordnet when its files can be read (auto, the default)")
      .Option("lexicon-dir", &settings.lexicon_dir, "DIR",
              "directory of WordNet's noun files (default: $ROAR_WORDNET_DIR, else "
              "/usr/share/wordnet)")
      .Flag("known-only", &settings.known_only,
            "serve only objects ROAR holds evidence or predictions about; others are NOT_FOUND "
            "(no lexical inference)")
      .Option("auth", &settings.auth, "off|writes|all",
              "which calls need a bearer token: none, writes and administration, or all")
      .Option("admin-token-file", &settings.admin_token_file, "FILE",
              "with --auth: if FILE does not exist, create an admin token and write its secret "
              "there (mode 0600)")
      .Option("tls-cert", &settings.tls_cert, "FILE", "TLS: the server's PEM certificate chain")
      .Option("tls-key", &settings.tls_key, "FILE", "TLS: the server's PEM private key")
      .Option("tls-client-ca", &settings.tls_client_ca, "FILE",
              "mutual TLS: clients must present a certificate signed by this PEM CA")
      .Option("metrics-listen", &options.metrics_listen, "ADDR",
              "HOST:PORT of the Prometheus metrics endpoint (GET /metrics); empty: none")
      .Option("drain-notice-ms", &settings.drain_notice_ms, "N",
              "on SIGTERM or SIGINT health says NOT_SERVING for N ms while calls are still "
              "accepted, so that load balancers stop sending")
      .Option("drain-seconds", &settings.drain_seconds, "N",
              "then streams are told to end, new calls are refused and calls in flight get up "
              "to N seconds to finish; the server stops as soon as none is left")
      .Flag("check-config", &check_config,
            "check the configuration (file and flags), print it and exit: 0 if valid, 2 if not")
      .Flag("print-config", &print_config,
            "print the effective configuration as a configuration file and exit")
      .Flag("version", &version, "print the version and exit")
      .CommandLineOnly({"check-config", "print-config", "version"});
  if (auto exit_code = args.ParseMain(argc, argv)) return *exit_code;
  if (version) {
    std::cout << "roar-server " << roar::server::Version() << "\n";
    return roar::cli::kExitOk;
  }
  if (print_config) {
    std::cout << args.ConfigText();
    return roar::cli::kExitOk;
  }
  const std::string with = config_file.empty() ? "" : "with " + config_file + ": ";
  absl::StatusOr<roar::server::ServerConfig> config = roar::server::ResolveSettings(settings);
  if (!config.ok()) {
    return roar::cli::FailWith(
        "roar-server",
        absl::Status(config.status().code(), with + std::string(config.status().message())),
        roar::cli::kExitUsage);
  }
  if (check_config) {
    std::cout << args.ConfigText();
    std::cerr << "roar-server: configuration is valid"
              << (config_file.empty() ? "" : " (" + config_file + " and flags)") << "\n";
    return roar::cli::kExitOk;
  }
  if (settings.replication_password_file.empty()) {
    if (const char* env = std::getenv("ROAR_REPLICATION_PASSWORD"); env != nullptr) {
      config->options.replication_password = env;
    }
  }

  auto server = roar::server::Server::Start(config->options);
  if (!server.ok()) {
    roar::log::Error("server_start_failed").Kv("error", server.status().ToString());
    return roar::cli::FailWith("roar-server", server.status(), roar::cli::kExitFailure);
  }
  int sig = 0;
  sigwait(&stop_signals, &sig);
  roar::log::Info("server_stopping").Kv("signal", sig == SIGINT ? "SIGINT" : "SIGTERM");
  (*server)->Shutdown(config->drain_grace, config->drain_notice);
  return roar::cli::kExitOk;
}
