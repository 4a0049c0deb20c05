// What the server is configured with: ServerOptions and the settings it
// holds, the parsers of the settings given by name, and roar-server's
// settings as given (ServerSettings) with their checks (ResolveSettings).
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace grpc {
class CallbackGenericService;
}

namespace roar::server {

// Fault injection for tests: what every training worker does once it has
// read its data. No flag, configuration line or environment variable sets
// it; only a program that links the server library (a test) can.
enum class TrainingFault {
  kNone,
  kCrash,  // dies of SIGSEGV
  kHang,   // never ends (until the time limit or a cancel kills it)
};

// Background learning: which learners retrain when, and what they store.
struct LearningOptions {
  // Learners the schedule trains, one job each, in order ("ha", "mmr"); empty:
  // learning is off (no training; stored models are still served).
  std::vector<std::string> learners = {"ha"};
  // Retrain once this much new evidence arrived: each committed transaction
  // counts the objects it observed (what NOTIFY reports; at start, the
  // observations newer than the newest model). 0: never.
  uint64_t retrain_after_observations = 1000;
  // Once that much evidence arrived, wait until none arrived for
  // `retrain_settle` before the job starts, so that a burst (an import, a
  // peer site catching up, a robot's run) ends first and is learned in one
  // job rather than in one job per thousand observations competing with it;
  // but start at the latest `retrain_settle_max` after the count was reached,
  // so that a steady stream is still learned. 0: start at once.
  std::chrono::milliseconds retrain_settle{2000};
  std::chrono::milliseconds retrain_settle_max{60000};
  // Retrain this long after the last training if new evidence arrived since
  // (0: never).
  std::chrono::seconds retrain_after{3600};
  // Stored predictions: the unknown cells of each object whose calibrated
  // probability is >= prediction_min_score, with confidence >=
  // prediction_floor, at most predictions_per_object of them, most probable
  // first. Those below 0.5 are candidates, served only where a read asks for
  // them (GetAffordances min_score, FindSubstitutes/FindObjects
  // min_inferred_score).
  double prediction_floor = 0.2;
  double prediction_min_score = 0.01;
  size_t predictions_per_object = 50;
  // Models whose predictions are kept: the newest N and the active one.
  size_t model_retention = 5;
  // Share of the known cells withheld to validate a new model (promotion).
  double validation_fraction = 0.1;
  // The niceness (0-19) of the training thread and of its database backend
  // (when local), so that serving keeps the CPU. The training worker process
  // has it too (it inherits the thread's), in a session of its own whose
  // scheduling group (autogroup) gets this niceness as well.
  int training_nice = 19;
  // The processors the training work may run on: its worker process, its
  // thread and its database backend (when local). "auto": every processor
  // this server may run on but the lowest-numbered, when it may run on two
  // or more, so that serving always has one that no training runs on;
  // "all": no restriction; or a list such as "1,3-5".
  std::string training_cpus = "auto";
  // A job running longer than this is stopped and fails (0: no limit). The
  // worker process is killed at once; the database phases check it between
  // steps.
  std::chrono::milliseconds time_limit = std::chrono::hours(1);
  // The training worker executable (see training_worker.h; empty:
  // roar-train-worker next to the running program, or the build tree's).
  std::filesystem::path worker;
  // Tests only (see TrainingFault).
  TrainingFault fault = TrainingFault::kNone;
  // Whether training jobs add WordNet's lexical features to the objects
  // (README "The lexicon"), and its directory (empty: the default one). The
  // server sets them from its lexicon (LexiconOptions) when it is on.
  bool lexicon = false;
  std::filesystem::path lexicon_dir;
};

// How the server answers for objects it has never observed (README "Objects
// ROAR has never observed").
enum class LexiconMode {
  kOff,      // NOT_FOUND, as for any name it does not know
  kWordNet,  // inferred from the nearest known objects in WordNet; its files must be readable
  kAuto,     // kWordNet when WordNet's files can be read, else kOff (and a log line says why)
};
// "off", "wordnet", "auto".
const char* LexiconModeName(LexiconMode mode);
absl::StatusOr<LexiconMode> ParseLexiconMode(const std::string& name);

// The lexicon that serves objects ROAR has never observed.
struct LexiconOptions {
  // Off for a server a program builds (tests, benchmarks, embedders opt in);
  // roar-server's default is kAuto.
  LexiconMode mode = LexiconMode::kOff;
  // WordNet's directory (index.noun, data.noun); empty: $ROAR_WORDNET_DIR,
  // else /usr/share/wordnet (learners::Lexicon::DefaultDir()).
  std::filesystem::path dir;
  // At most this many nearest known objects lend their cells ...
  size_t neighbours = 5;
  // ... those whose words are at least this similar (Wu–Palmer similarity of
  // their most similar pair of noun senses).
  double min_similarity = 0.8;
};

// Which calls need a bearer token (see proto/roar/v1/tokens.proto).
enum class AuthMode {
  kOff,     // none: anyone who reaches the port may do anything
  kWrites,  // writes and administration; queries are open
  kAll,     // every call except health
};
// "off", "writes", "all".
const char* AuthModeName(AuthMode mode);
absl::StatusOr<AuthMode> ParseAuthMode(const std::string& name);

// The processors a LearningOptions::training_cpus setting names, each one
// this process may run on; empty: no restriction. InvalidArgument naming the
// part of `spec` that is wrong.
absl::StatusOr<std::vector<int>> ResolveTrainingCpus(const std::string& spec);

// Everything roar-server can be configured with.
struct ServerOptions {
  // gRPC listening address; port 0 picks a free port (see Server::port()).
  std::string listen = "127.0.0.1:50051";
  // libpq connection string or URI of an external PostgreSQL; empty: start
  // an embedded cluster in data_dir.
  std::string db;
  // With db: the read model, the write pool and administration log in as
  // roar_reader, roar_writer and roar_admin (duties.h; README "Per-duty
  // logins"). The embedded cluster always does.
  bool db_duty_logins = false;
  // Data directory of the embedded cluster (empty: DefaultDataDir()).
  std::filesystem::path data_dir;
  // fsync for the embedded cluster (tests turn it off).
  bool durable = true;
  // If set, a fresh embedded data directory is copied from this template.
  std::filesystem::path pg_template_dir;
  // This site's name; every local observation carries it.
  std::string site = "local";
  // Password of the role roar_replication that peer sites connect as (empty:
  // the role keeps whatever login it has; peers cannot connect without one).
  std::string replication_password;
  // TCP port of the embedded cluster, for peer sites (0: unix socket only).
  int pg_port = 0;
  // Address the embedded cluster listens on when pg_port is set.
  std::string pg_listen = "127.0.0.1";
  // The PostgreSQL server log, if readable, for the errors of subscriptions
  // to peers (the embedded cluster's log is found without it).
  std::filesystem::path pg_log;
  // Database connections for writes and administration (one call each).
  size_t db_connections = 4;
  // How long an Observe keeps trying while the database cannot be reached
  // (an embedded cluster restarting after a crash) before UNAVAILABLE; never
  // past the call's deadline. 0: UNAVAILABLE at once.
  std::chrono::milliseconds write_retry{5000};
  // Most items per request: observations of an Observe, cells of a
  // ScoreRelations, scene objects of a FindSubstitutes.
  size_t max_batch = 10000;
  // Changes kept for resuming WatchAffordances streams.
  size_t change_log_capacity = 10000;
  // Most open server streams (WatchAffordances and Health/Watch together);
  // one more is refused RESOURCE_EXHAUSTED.
  size_t max_streams = 1024;
  // Background learning.
  LearningOptions learning;
  // Objects never observed: inferred from the lexicon, or NOT_FOUND.
  LexiconOptions lexicon;
  // Only objects with evidence or predictions are served (unknown ones are
  // NOT_FOUND); the lexicon is not loaded, whatever `lexicon` says.
  bool known_only = false;
  // Which calls need a token.
  AuthMode auth = AuthMode::kOff;
  // With auth on and this file absent: an admin token is created and its
  // secret written to the file (mode 0600), to bootstrap administration.
  std::filesystem::path admin_token_file;
  // TLS: PEM certificate chain and private key of the server (both or
  // neither; neither: plaintext).
  std::filesystem::path tls_cert;
  std::filesystem::path tls_key;
  // With TLS: clients must present a certificate signed by this CA (PEM).
  std::filesystem::path tls_client_ca;
  // HOST:PORT of the Prometheus metrics endpoint (GET /metrics); empty: none.
  std::string metrics_listen;
  // The read model rebuilds its whole snapshot on every change instead of
  // copying only what the change touches (a benchmark's baseline; slow).
  bool read_model_full_rebuild = false;
  // Answers calls of methods ROAR does not serve, instead of UNIMPLEMENTED
  // (a benchmark's baseline handler next to ROAR's services; gRPC takes one
  // generic service per server, which the server itself holds). Must outlive
  // the server.
  grpc::CallbackGenericService* generic_service = nullptr;
};

// The PEM files of a server's TLS settings, read and checked.
struct TlsFiles {
  std::string cert_chain;  // --tls-cert
  std::string private_key;  // --tls-key
  std::string client_ca;  // --tls-client-ca (empty: none)
};

// Reads the TLS files of `options` (none: an empty TlsFiles) and checks that
// the key belongs to the certificate; INVALID_ARGUMENT names the flag and
// file, or both files of a key that does not match.
absl::StatusOr<TlsFiles> ReadTlsFiles(const ServerOptions& options);

// ReadTlsFiles without the contents: Server::Start checks this first;
// --check-config too.
absl::Status CheckTlsFiles(const ServerOptions& options);

// roar-server's settings as its command line and configuration file give
// them, before they are checked: the options that take a value as it is
// written (in `options`), and the others as written (numbers signed, so that
// a negative one is refused rather than wrapped; modes by name; files by
// path). The defaults are those of ServerOptions.
struct ServerSettings {
  ServerSettings();

  // listen, db, db_duty_logins, site, pg_port, pg_listen, metrics_listen,
  // learning.prediction_floor, learning.prediction_min_score and
  // learning.training_cpus, as they are.
  ServerOptions options;
  std::string data_dir;  // empty: DefaultDataDir()
  std::string pg_log;
  std::string admin_token_file;
  std::string tls_cert, tls_key, tls_client_ca;
  // The first line of this file is the replication password (empty: none).
  std::string replication_password_file;
  int db_connections;
  double write_retry_seconds;
  int max_batch;
  int change_log;
  int max_streams;
  // "off", "both" (every learner, one job each) or a learner's name
  // (learners::LearnerNames()).
  std::string learners;
  int64_t retrain_after_observations;
  int64_t retrain_after_seconds;
  double retrain_settle_seconds;
  double retrain_settle_max_seconds;
  int64_t predictions_per_object;
  int64_t model_retention;
  int64_t training_time_limit_seconds;
  std::string auth;  // ParseAuthMode
  // ParseLexiconMode ("auto": roar-server's default), WordNet's directory
  // (empty: the default one) and --known-only.
  std::string lexicon = "auto";
  std::string lexicon_dir;
  bool known_only = false;
  // How a stop signal drains the server (Server::Shutdown's grace, notice).
  int drain_seconds = 10;
  int drain_notice_ms = 1000;
};

// A checked configuration: the server's options and how it drains.
struct ServerConfig {
  ServerOptions options;
  std::chrono::seconds drain_grace{10};
  std::chrono::milliseconds drain_notice{1000};
};

// Checks `settings` as the server would before anything starts (all that
// roar-server --check-config does: values, the TLS files, the replication
// password file, the data directory) and makes the configuration from them.
// INVALID_ARGUMENT names the option that is wrong by its flag ("--max-batch
// must be at least 1").
absl::StatusOr<ServerConfig> ResolveSettings(const ServerSettings& settings);

}  // namespace roar::server
