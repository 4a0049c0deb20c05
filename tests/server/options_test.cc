// roar/server/options.h: the checks of roar-server's settings (ResolveSettings)
// and what a valid configuration becomes.
#include "roar/server/options.h"

#include <cmath>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <functional>
#include <fstream>
#include <string>

#include "roar/learners/learner.h"

namespace roar::server {
namespace {

// Settings that are valid on any machine: the embedded cluster in a fresh
// temporary directory's child.
class ServerSettingsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/roar-options-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
    settings_.data_dir = (dir_ / "data").string();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // The message of the error `settings_` resolve to (empty if they are valid).
  std::string Error() const {
    absl::StatusOr<ServerConfig> config = ResolveSettings(settings_);
    if (config.ok()) return "";
    EXPECT_EQ(config.status().code(), absl::StatusCode::kInvalidArgument) << config.status();
    return std::string(config.status().message());
  }

  std::string Write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return (dir_ / name).string();
  }

  std::filesystem::path dir_;
  ServerSettings settings_;
};

TEST_F(ServerSettingsTest, DefaultsResolveToTheDefaultOptions) {
  absl::StatusOr<ServerConfig> config = ResolveSettings(settings_);
  ASSERT_TRUE(config.ok()) << config.status();
  const ServerOptions defaults;
  const ServerOptions& o = config->options;
  EXPECT_EQ(o.listen, defaults.listen);
  EXPECT_EQ(o.data_dir, dir_ / "data");
  EXPECT_EQ(o.db_connections, defaults.db_connections);
  EXPECT_EQ(o.max_batch, defaults.max_batch);
  EXPECT_EQ(o.change_log_capacity, defaults.change_log_capacity);
  EXPECT_EQ(o.max_streams, defaults.max_streams);
  EXPECT_EQ(o.auth, AuthMode::kOff);
  EXPECT_EQ(o.learning.learners, defaults.learning.learners);
  EXPECT_EQ(o.learning.retrain_after_observations, defaults.learning.retrain_after_observations);
  EXPECT_EQ(o.learning.retrain_after, defaults.learning.retrain_after);
  EXPECT_EQ(o.learning.retrain_settle, defaults.learning.retrain_settle);
  EXPECT_EQ(o.learning.retrain_settle_max, defaults.learning.retrain_settle_max);
  EXPECT_EQ(o.learning.predictions_per_object, defaults.learning.predictions_per_object);
  EXPECT_EQ(o.learning.model_retention, defaults.learning.model_retention);
  EXPECT_EQ(o.learning.time_limit, defaults.learning.time_limit);
  EXPECT_TRUE(o.replication_password.empty());
  EXPECT_EQ(config->drain_grace, std::chrono::seconds(10));
  EXPECT_EQ(config->drain_notice, std::chrono::milliseconds(1000));
}

TEST_F(ServerSettingsTest, ValuesBecomeTheOptions) {
  settings_.db_connections = 7;
  settings_.max_batch = 300;
  settings_.change_log = 20;
  settings_.max_streams = 9;
  settings_.auth = "writes";
  settings_.retrain_after_observations = 0;
  settings_.retrain_after_seconds = 60;
  settings_.retrain_settle_seconds = 0.25;
  settings_.retrain_settle_max_seconds = 0;
  settings_.predictions_per_object = 3;
  settings_.model_retention = 2;
  settings_.training_time_limit_seconds = 0;
  settings_.drain_seconds = 0;
  settings_.drain_notice_ms = 250;
  settings_.replication_password_file = Write("password", "s3cret\nignored\n");
  absl::StatusOr<ServerConfig> config = ResolveSettings(settings_);
  ASSERT_TRUE(config.ok()) << config.status();
  const ServerOptions& o = config->options;
  EXPECT_EQ(o.db_connections, 7u);
  EXPECT_EQ(o.max_batch, 300u);
  EXPECT_EQ(o.change_log_capacity, 20u);
  EXPECT_EQ(o.max_streams, 9u);
  EXPECT_EQ(o.auth, AuthMode::kWrites);
  EXPECT_EQ(o.learning.retrain_after_observations, 0u);
  EXPECT_EQ(o.learning.retrain_after, std::chrono::seconds(60));
  EXPECT_EQ(o.learning.retrain_settle, std::chrono::milliseconds(250));
  EXPECT_EQ(o.learning.retrain_settle_max, std::chrono::milliseconds(0));
  EXPECT_EQ(o.learning.predictions_per_object, 3u);
  EXPECT_EQ(o.learning.model_retention, 2u);
  EXPECT_EQ(o.learning.time_limit, std::chrono::seconds(0));
  EXPECT_EQ(o.replication_password, "s3cret");
  EXPECT_EQ(config->drain_grace, std::chrono::seconds(0));
  EXPECT_EQ(config->drain_notice, std::chrono::milliseconds(250));
}

TEST_F(ServerSettingsTest, LearnersAreTheRegisteredOnes) {
  const std::vector<std::string> names = learners::LearnerNames();
  ASSERT_FALSE(names.empty());
  for (const std::string& name : names) {
    settings_.learners = name;
    absl::StatusOr<ServerConfig> config = ResolveSettings(settings_);
    ASSERT_TRUE(config.ok()) << name << ": " << config.status();
    EXPECT_EQ(config->options.learning.learners, std::vector<std::string>{name});
  }
  settings_.learners = "both";
  absl::StatusOr<ServerConfig> both = ResolveSettings(settings_);
  ASSERT_TRUE(both.ok()) << both.status();
  EXPECT_EQ(both->options.learning.learners, names);
  settings_.learners = "off";
  absl::StatusOr<ServerConfig> off = ResolveSettings(settings_);
  ASSERT_TRUE(off.ok()) << off.status();
  EXPECT_TRUE(off->options.learning.learners.empty());

  settings_.learners = "svm";
  const std::string error = Error();
  EXPECT_NE(error.find("--learners"), std::string::npos) << error;
  EXPECT_NE(error.find("'svm'"), std::string::npos) << error;
  for (const std::string& name : names) EXPECT_NE(error.find(name), std::string::npos) << error;
}

// Each bad value is refused naming its flag.
TEST_F(ServerSettingsTest, ABadValueNamesItsOption) {
  struct Case {
    const char* flag;
    std::function<void(ServerSettings&)> spoil;
  };
  const Case cases[] = {
      {"--listen", [](ServerSettings& s) { s.options.listen = "localhost"; }},
      {"--listen", [](ServerSettings& s) { s.options.listen = "127.0.0.1:70000"; }},
      {"--db-connections", [](ServerSettings& s) { s.db_connections = 0; }},
      {"--max-batch", [](ServerSettings& s) { s.max_batch = -1; }},
      {"--change-log", [](ServerSettings& s) { s.change_log = 0; }},
      {"--max-streams", [](ServerSettings& s) { s.max_streams = 0; }},
      {"--drain-seconds", [](ServerSettings& s) { s.drain_seconds = -1; }},
      {"--drain-notice-ms", [](ServerSettings& s) { s.drain_notice_ms = 600001; }},
      {"--pg-port", [](ServerSettings& s) { s.options.pg_port = 65536; }},
      {"--site", [](ServerSettings& s) { s.options.site = ""; }},
      {"--auth", [](ServerSettings& s) { s.auth = "some"; }},
      {"--retrain-after-observations",
       [](ServerSettings& s) { s.retrain_after_observations = -1; }},
      {"--retrain-after", [](ServerSettings& s) { s.retrain_after_seconds = -5; }},
      {"--retrain-settle", [](ServerSettings& s) { s.retrain_settle_seconds = -1; }},
      {"--retrain-settle-max",
       [](ServerSettings& s) { s.retrain_settle_max_seconds = std::nan(""); }},
      {"--predictions-per-object", [](ServerSettings& s) { s.predictions_per_object = 0; }},
      {"--model-retention", [](ServerSettings& s) { s.model_retention = 0; }},
      {"--prediction-floor", [](ServerSettings& s) { s.options.learning.prediction_floor = 1.5; }},
      {"--prediction-min-score",
       [](ServerSettings& s) { s.options.learning.prediction_min_score = -0.1; }},
      {"--training-time-limit", [](ServerSettings& s) { s.training_time_limit_seconds = -1; }},
      {"--training-cpus", [](ServerSettings& s) { s.options.learning.training_cpus = "x"; }},
      {"--tls-cert", [](ServerSettings& s) { s.tls_cert = "/nonexistent/cert.pem"; }},
      {"--tls-client-ca", [](ServerSettings& s) { s.tls_client_ca = "/nonexistent/ca.pem"; }},
      {"--pg-log", [](ServerSettings& s) { s.pg_log = "/nonexistent/postgresql.log"; }},
      {"--data-dir", [](ServerSettings& s) { s.data_dir = "/proc/self/status/data"; }},
      {"--replication-password-file",
       [](ServerSettings& s) { s.replication_password_file = "/nonexistent/password"; }},
  };
  for (const Case& c : cases) {
    ServerSettings saved = settings_;
    c.spoil(settings_);
    const std::string error = Error();
    EXPECT_NE(error.find(c.flag), std::string::npos) << c.flag << ": '" << error << "'";
    settings_ = saved;
  }
  EXPECT_EQ(Error(), "") << "the settings are valid again";
}

TEST_F(ServerSettingsTest, AnEmptyPasswordFileIsRefused) {
  settings_.replication_password_file = Write("empty", "");
  const std::string error = Error();
  EXPECT_NE(error.find("--replication-password-file"), std::string::npos) << error;
}

TEST_F(ServerSettingsTest, TlsFilesGoTogetherAndMustBePem) {
  settings_.tls_cert = Write("cert.pem", "not a certificate\n");
  std::string error = Error();
  EXPECT_NE(error.find("--tls-cert and --tls-key go together"), std::string::npos) << error;
  settings_.tls_key = Write("key.pem", "not a key either\n");
  error = Error();
  EXPECT_NE(error.find("is not a PEM file"), std::string::npos) << error;
  EXPECT_NE(error.find("--tls-"), std::string::npos) << error;
}

// roar-server infers objects it has never observed from WordNet when its
// files are there (auto); a server a program builds does not unless asked.
TEST_F(ServerSettingsTest, TheLexiconIsAutoForRoarServerAndOffForAProgram) {
  EXPECT_EQ(ServerOptions().lexicon.mode, LexiconMode::kOff);
  absl::StatusOr<ServerConfig> config = ResolveSettings(settings_);
  ASSERT_TRUE(config.ok()) << config.status();
  EXPECT_EQ(config->options.lexicon.mode, LexiconMode::kAuto);
  EXPECT_FALSE(config->options.known_only);
  // auto with no WordNet where it looks is not an error: the server starts
  // with the lexicon off.
  settings_.lexicon_dir = (dir_ / "no-wordnet").string();
  EXPECT_EQ(Error(), "");
  settings_.lexicon = "off";
  config = ResolveSettings(settings_);
  ASSERT_TRUE(config.ok()) << config.status();
  EXPECT_EQ(config->options.lexicon.mode, LexiconMode::kOff);
}

TEST_F(ServerSettingsTest, LexiconWordNetNeedsItsFilesAndNamesThePackage) {
  settings_.lexicon = "wordnet";
  settings_.lexicon_dir = (dir_ / "no-wordnet").string();
  std::string error = Error();
  EXPECT_NE(error.find("--lexicon wordnet"), std::string::npos) << error;
  EXPECT_NE(error.find("wordnet-base"), std::string::npos) << error;
  EXPECT_NE(error.find("no-wordnet/index.noun"), std::string::npos) << error;
  settings_.lexicon = "word-net";
  error = Error();
  EXPECT_NE(error.find("--lexicon: expected wordnet, off or auto, got 'word-net'"),
            std::string::npos)
      << error;
}

TEST_F(ServerSettingsTest, KnownOnlyTurnsTheLexiconOff) {
  settings_.known_only = true;
  absl::StatusOr<ServerConfig> config = ResolveSettings(settings_);
  ASSERT_TRUE(config.ok()) << config.status();
  EXPECT_TRUE(config->options.known_only);
  EXPECT_EQ(config->options.lexicon.mode, LexiconMode::kOff);
  settings_.lexicon = "wordnet";
  const std::string error = Error();
  EXPECT_NE(error.find("--known-only"), std::string::npos) << error;
  EXPECT_NE(error.find("--lexicon wordnet"), std::string::npos) << error;
}

TEST_F(ServerSettingsTest, AnExternalDatabaseNeedsNoDataDirectory) {
  settings_.data_dir = "/proc/self/status/data";
  settings_.options.db = "postgresql://localhost/roar";
  EXPECT_EQ(Error(), "");
}

}  // namespace
}  // namespace roar::server
