// roar-server: the ROAR knowledge service.
#include <signal.h>

#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "absl/strings/str_cat.h"
#include "roar/common/args.h"
#include "roar/common/log.h"
#include "roar/common/status.h"
#include "roar/server/embedded_postgres.h"
#include "roar/server/server.h"

namespace {

// A TCP port number in 0..65535 (0: any free port).
bool IsPort(const std::string& text) {
  int port = -1;
  auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), port);
  return !text.empty() && ec == std::errc() && ptr == text.data() + text.size() && port >= 0 &&
         port <= 65535;
}

// What the server would refuse or trip over, checked before anything starts
// (also all that --check-config does).
absl::Status CheckSettings(const roar::server::ServerOptions& options, int db_connections,
                           int max_batch, int change_log, int max_streams, int drain_seconds,
                           int drain_notice_ms, const std::string& replication_password_file) {
  auto invalid = [](auto... parts) { return absl::InvalidArgumentError(absl::StrCat(parts...)); };
  if (auto cpus = roar::server::ResolveTrainingCpus(options.learning.training_cpus); !cpus.ok()) {
    return cpus.status();
  }
  size_t colon = options.listen.rfind(':');
  if (colon == std::string::npos || colon == 0 || !IsPort(options.listen.substr(colon + 1))) {
    return invalid("--listen: expected HOST:PORT (port 0-65535), got '", options.listen, "'");
  }
  if (db_connections < 1) return invalid("--db-connections must be at least 1");
  if (max_batch < 1) return invalid("--max-batch must be at least 1");
  if (change_log < 1) return invalid("--change-log must be at least 1");
  if (max_streams < 1) return invalid("--max-streams must be at least 1");
  if (drain_seconds < 0) return invalid("--drain-seconds must not be negative");
  if (drain_notice_ms < 0 || drain_notice_ms > 600000) {
    return invalid("--drain-notice-ms must be in [0, 600000]");
  }
  if (options.pg_port < 0 || options.pg_port > 65535) {
    return invalid("--pg-port: expected 0-65535, got ", options.pg_port);
  }
  if (options.site.empty()) return invalid("--site must not be empty");
  if (options.tls_cert.empty() != options.tls_key.empty()) {
    return invalid("--tls-cert and --tls-key go together");
  }
  if (!options.tls_client_ca.empty() && options.tls_cert.empty()) {
    return invalid("--tls-client-ca needs --tls-cert and --tls-key");
  }
  for (const auto& [flag, file] :
       {std::pair{"--tls-cert", options.tls_cert}, std::pair{"--tls-key", options.tls_key},
        std::pair{"--tls-client-ca", options.tls_client_ca}}) {
    if (!file.empty() && !std::ifstream(file)) {
      return invalid(flag, ": cannot read '", file.string(), "'");
    }
  }
  // PEM contents, and a key that belongs to the certificate.
  ROAR_RETURN_IF_ERROR(roar::server::CheckTlsFiles(options));
  if (!replication_password_file.empty()) {
    std::ifstream in(replication_password_file);
    std::string password;
    if (!in || !std::getline(in, password) || password.empty()) {
      return invalid("--replication-password-file: cannot read a password from '",
                     replication_password_file, "'");
    }
  }
  if (options.db.empty()) {
    // The embedded cluster's directory, or the nearest parent it will be made in.
    std::error_code ec;
    std::filesystem::path dir = std::filesystem::absolute(options.data_dir, ec);
    while (!dir.empty() && !std::filesystem::exists(dir, ec) && dir != dir.parent_path()) {
      dir = dir.parent_path();
    }
    if (!std::filesystem::is_directory(dir, ec)) {
      return invalid("--data-dir: '", dir.string(), "' is not a directory");
    }
  }
  if (!options.pg_log.empty() && !std::filesystem::exists(options.pg_log)) {
    return invalid("--pg-log: '", options.pg_log.string(), "' does not exist");
  }
  return absl::OkStatus();
}

}  // namespace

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
  int max_streams = static_cast<int>(options.max_streams);
  std::string replication_password_file;
  std::string pg_log;
  std::string learners = "ha";
  int64_t retrain_after_observations =
      static_cast<int64_t>(options.learning.retrain_after_observations);
  int64_t retrain_after_s = options.learning.retrain_after.count();
  int64_t predictions_per_object = static_cast<int64_t>(options.learning.predictions_per_object);
  int64_t model_retention = static_cast<int64_t>(options.learning.model_retention);
  int64_t training_time_limit_s =
      std::chrono::duration_cast<std::chrono::seconds>(options.learning.time_limit).count();
  std::string config_file;
  int drain_seconds = 10;
  int drain_notice_ms = 1000;
  bool check_config = false;
  bool print_config = false;
  std::string auth = "off";
  std::string admin_token_file, tls_cert, tls_key, tls_client_ca;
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
      .Option("data-dir", &data_dir, "DIR", "data directory of the embedded cluster")
      .Option("site", &options.site, "NAME", "this site's name, carried by every local observation")
      .Option("db-connections", &db_connections, "N",
              "database connections for writes and administration")
      .Option("max-batch", &max_batch, "N",
              "most observations per Observe, cells per ScoreRelations, scene objects per "
              "FindSubstitutes")
      .Option("change-log", &change_log, "N", "changes kept for resuming WatchAffordances")
      .Option("max-streams", &max_streams, "N",
              "most open streams (WatchAffordances and Health/Watch together)")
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
      .Option("prediction-min-score", &options.learning.prediction_min_score, "P",
              "store predictions with calibrated probability >= P (below 0.5: candidates, "
              "served only to reads that ask for them)")
      .Option("predictions-per-object", &predictions_per_object, "N",
              "store at most N predictions per object, best first")
      .Option("model-retention", &model_retention, "N",
              "keep the predictions of the N newest models (and of the active one)")
      .Option("training-time-limit", &training_time_limit_s, "SECONDS",
              "stop a training job that runs longer and mark it failed (0: no limit)")
      .Option("training-cpus", &options.learning.training_cpus, "auto|all|LIST",
              "processors the training work (worker, thread, database backend) may run on: auto "
              "= all but the lowest-numbered when there are two or more, so that serving keeps "
              "one; all; or a list such as 1,3-5")
      .Option("auth", &auth, "off|writes|all",
              "which calls need a bearer token: none, writes and administration, or all")
      .Option("admin-token-file", &admin_token_file, "FILE",
              "with --auth: if FILE does not exist, create an admin token and write its secret "
              "there (mode 0600)")
      .Option("tls-cert", &tls_cert, "FILE", "TLS: the server's PEM certificate chain")
      .Option("tls-key", &tls_key, "FILE", "TLS: the server's PEM private key")
      .Option("tls-client-ca", &tls_client_ca, "FILE",
              "mutual TLS: clients must present a certificate signed by this PEM CA")
      .Option("metrics-listen", &options.metrics_listen, "ADDR",
              "HOST:PORT of the Prometheus metrics endpoint (GET /metrics); empty: none")
      .Option("drain-notice-ms", &drain_notice_ms, "N",
              "on SIGTERM or SIGINT health says NOT_SERVING for N ms while calls are still "
              "accepted, so that load balancers stop sending")
      .Option("drain-seconds", &drain_seconds, "N",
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
  options.data_dir = data_dir;
  options.pg_log = pg_log;
  options.admin_token_file = admin_token_file;
  options.tls_cert = tls_cert;
  options.tls_key = tls_key;
  options.tls_client_ca = tls_client_ca;
  if (auto mode = roar::server::ParseAuthMode(auth); mode.ok()) {
    options.auth = *mode;
  } else {
    std::cerr << "roar-server: " << (config_file.empty() ? "" : "with " + config_file + ": ")
              << mode.status().message() << "\n";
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
      options.learning.prediction_floor > 1 || !(options.learning.prediction_min_score >= 0) ||
      options.learning.prediction_min_score > 1 || training_time_limit_s < 0 ||
      training_time_limit_s > 100LL * 365 * 24 * 3600) {
    std::cerr << "roar-server: --retrain-after-observations and --retrain-after must be >= 0, "
                 "--predictions-per-object and --model-retention >= 1, --prediction-floor and "
                 "--prediction-min-score in [0, 1], --training-time-limit in [0, 100 years]\n";
    return roar::cli::kExitUsage;
  }
  options.learning.time_limit = std::chrono::seconds(training_time_limit_s);
  options.learning.retrain_after_observations = static_cast<uint64_t>(retrain_after_observations);
  options.learning.retrain_after = std::chrono::seconds(retrain_after_s);
  options.learning.predictions_per_object = static_cast<size_t>(predictions_per_object);
  options.learning.model_retention = static_cast<size_t>(model_retention);
  if (absl::Status s = CheckSettings(options, db_connections, max_batch, change_log, max_streams,
                                     drain_seconds, drain_notice_ms, replication_password_file);
      !s.ok()) {
    std::cerr << "roar-server: " << (config_file.empty() ? "" : "with " + config_file + ": ")
              << s.message() << "\n";
    return roar::cli::kExitUsage;
  }
  if (check_config) {
    std::cout << args.ConfigText();
    std::cerr << "roar-server: configuration is valid"
              << (config_file.empty() ? "" : " (" + config_file + " and flags)") << "\n";
    return roar::cli::kExitOk;
  }
  options.db_connections = static_cast<size_t>(db_connections);
  options.max_batch = static_cast<size_t>(max_batch);
  options.change_log_capacity = static_cast<size_t>(change_log);
  options.max_streams = static_cast<size_t>(max_streams);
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
  (*server)->Shutdown(std::chrono::seconds(drain_seconds),
                      std::chrono::milliseconds(drain_notice_ms));
  return roar::cli::kExitOk;
}
