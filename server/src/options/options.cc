// The server's settings: names of the modes, the training processors, the
// checks of the TLS files, and roar-server's settings checked and resolved.
#include "roar/server/options.h"

#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/x509.h>
#include <sched.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "roar/common/status.h"
#include "roar/learners/learner.h"
#include "roar/learners/lexicon.h"

namespace roar::server {
namespace {

// A TCP port number in 0..65535 (0: any free port).
bool IsPort(const std::string& text) {
  int port = -1;
  auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), port);
  return !text.empty() && ec == std::errc() && ptr == text.data() + text.size() && port >= 0 &&
         port <= 65535;
}

absl::StatusOr<std::string> ReadPem(const std::filesystem::path& path, const char* flag) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return absl::InvalidArgumentError(
        absl::StrCat(flag, ": cannot read '", path.string(), "': ", std::strerror(errno)));
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (text.str().find("-----BEGIN ") == std::string::npos) {
    return absl::InvalidArgumentError(
        absl::StrCat(flag, ": '", path.string(), "' is not a PEM file"));
  }
  return text.str();
}

// Whether the key in `key_pem` (--tls-key) belongs to the first certificate of
// `cert_pem` (--tls-cert): gRPC would only fail to listen, as if the address
// were taken, so start-up says which files do not go together.
absl::Status CheckKeyMatchesCertificate(const std::string& key_pem, const std::string& cert_pem,
                                        const ServerOptions& opt) {
  struct Free {
    void operator()(BIO* b) const { BIO_free(b); }
    void operator()(X509* x) const { X509_free(x); }
    void operator()(EVP_PKEY* k) const { EVP_PKEY_free(k); }
  };
  // An encrypted key is not read (no passphrase prompt on the terminal).
  auto no_passphrase = [](char*, int, int, void*) { return -1; };
  std::unique_ptr<BIO, Free> cert_bio(
      BIO_new_mem_buf(cert_pem.data(), static_cast<int>(cert_pem.size())));
  std::unique_ptr<BIO, Free> key_bio(
      BIO_new_mem_buf(key_pem.data(), static_cast<int>(key_pem.size())));
  std::unique_ptr<X509, Free> cert(
      cert_bio ? PEM_read_bio_X509(cert_bio.get(), nullptr, no_passphrase, nullptr) : nullptr);
  std::unique_ptr<EVP_PKEY, Free> key(
      key_bio ? PEM_read_bio_PrivateKey(key_bio.get(), nullptr, no_passphrase, nullptr) : nullptr);
  const bool matches = cert && key && X509_check_private_key(cert.get(), key.get()) == 1;
  ERR_clear_error();  // leave no error of ours for gRPC's TLS on this thread
  if (!cert) {
    return absl::InvalidArgumentError(absl::StrCat("--tls-cert: '", opt.tls_cert.string(),
                                                   "' holds no PEM certificate that can be read"));
  }
  if (!key) {
    return absl::InvalidArgumentError(
        absl::StrCat("--tls-key: '", opt.tls_key.string(),
                     "' holds no PEM private key that can be read (an encrypted key must be "
                     "decrypted first, e.g. openssl pkey -in KEY -out PLAIN.key)"));
  }
  if (!matches) {
    return absl::InvalidArgumentError(absl::StrCat("the TLS key does not match the certificate (",
                                                   opt.tls_key.string(), ", ",
                                                   opt.tls_cert.string(), ")"));
  }
  return absl::OkStatus();
}

}  // namespace

const char* AuthModeName(AuthMode mode) {
  switch (mode) {
    case AuthMode::kOff:
      return "off";
    case AuthMode::kWrites:
      return "writes";
    case AuthMode::kAll:
      return "all";
  }
  return "off";
}

absl::StatusOr<AuthMode> ParseAuthMode(const std::string& name) {
  if (name == "off") return AuthMode::kOff;
  if (name == "writes") return AuthMode::kWrites;
  if (name == "all") return AuthMode::kAll;
  return absl::InvalidArgumentError(
      absl::StrCat("--auth: expected off, writes or all, got '", name, "'"));
}

const char* LexiconModeName(LexiconMode mode) {
  switch (mode) {
    case LexiconMode::kOff:
      return "off";
    case LexiconMode::kWordNet:
      return "wordnet";
    case LexiconMode::kAuto:
      return "auto";
  }
  return "off";
}

absl::StatusOr<LexiconMode> ParseLexiconMode(const std::string& name) {
  if (name == "off") return LexiconMode::kOff;
  if (name == "wordnet") return LexiconMode::kWordNet;
  if (name == "auto") return LexiconMode::kAuto;
  return absl::InvalidArgumentError(
      absl::StrCat("--lexicon: expected wordnet, off or auto, got '", name, "'"));
}

absl::StatusOr<std::vector<int>> ResolveTrainingCpus(const std::string& spec) {
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  if (sched_getaffinity(0, sizeof allowed, &allowed) != 0) {
    return absl::InternalError(absl::StrCat("sched_getaffinity: ", std::strerror(errno)));
  }
  std::vector<int> usable;
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (CPU_ISSET(c, &allowed)) usable.push_back(c);
  }
  auto usable_text = [&] {
    std::vector<std::string> parts;
    for (int c : usable) parts.push_back(std::to_string(c));
    return absl::StrJoin(parts, ",");
  };
  if (spec == "all") return std::vector<int>{};
  if (spec == "auto") {
    if (usable.size() < 2) return std::vector<int>{};
    return std::vector<int>(usable.begin() + 1, usable.end());
  }
  std::set<int> chosen;
  const std::vector<std::string> parts = absl::StrSplit(spec, ',');
  for (const std::string& part : parts) {
    auto bad = [&](const std::string& why) {
      return absl::InvalidArgumentError(absl::StrCat("--training-cpus '", spec, "': '", part,
                                                     "' ", why,
                                                     " (auto, all, or a list such as 1,3-5)"));
    };
    auto number = [](const std::string& text, int* out) {
      auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), *out);
      return ec == std::errc() && end == text.data() + text.size() && *out >= 0;
    };
    int first = 0, last = 0;
    if (auto dash = part.find('-'); dash != std::string_view::npos) {
      if (!number(part.substr(0, dash), &first) || !number(part.substr(dash + 1), &last)) {
        return bad("is not a processor number or range");
      }
      if (last < first) return bad("is a range that ends before it begins");
    } else if (number(part, &first)) {
      last = first;
    } else {
      return bad("is not a processor number or range");
    }
    for (int c = first; c <= last; ++c) {
      if (c >= CPU_SETSIZE || !CPU_ISSET(c, &allowed)) {
        return absl::InvalidArgumentError(
            absl::StrCat("--training-cpus '", spec, "': processor ", c,
                         " is not one this server may run on (", usable_text(), ")"));
      }
      chosen.insert(c);
    }
  }
  return std::vector<int>(chosen.begin(), chosen.end());
}

absl::StatusOr<TlsFiles> ReadTlsFiles(const ServerOptions& options) {
  if (options.tls_cert.empty() != options.tls_key.empty()) {
    return absl::InvalidArgumentError("--tls-cert and --tls-key go together");
  }
  TlsFiles files;
  if (options.tls_cert.empty()) {
    if (!options.tls_client_ca.empty()) {
      return absl::InvalidArgumentError("--tls-client-ca needs --tls-cert and --tls-key");
    }
    return files;
  }
  ROAR_ASSIGN_OR_RETURN(files.private_key, ReadPem(options.tls_key, "--tls-key"));
  ROAR_ASSIGN_OR_RETURN(files.cert_chain, ReadPem(options.tls_cert, "--tls-cert"));
  ROAR_RETURN_IF_ERROR(CheckKeyMatchesCertificate(files.private_key, files.cert_chain, options));
  if (!options.tls_client_ca.empty()) {
    ROAR_ASSIGN_OR_RETURN(files.client_ca, ReadPem(options.tls_client_ca, "--tls-client-ca"));
  }
  return files;
}

absl::Status CheckTlsFiles(const ServerOptions& options) { return ReadTlsFiles(options).status(); }

ServerSettings::ServerSettings() {
  const LearningOptions& learning = options.learning;
  db_connections = static_cast<int>(options.db_connections);
  write_retry_seconds = std::chrono::duration<double>(options.write_retry).count();
  max_batch = static_cast<int>(options.max_batch);
  change_log = static_cast<int>(options.change_log_capacity);
  max_streams = static_cast<int>(options.max_streams);
  learners = absl::StrJoin(learning.learners, ",");
  retrain_after_observations = static_cast<int64_t>(learning.retrain_after_observations);
  retrain_after_seconds = learning.retrain_after.count();
  retrain_settle_seconds = std::chrono::duration<double>(learning.retrain_settle).count();
  retrain_settle_max_seconds = std::chrono::duration<double>(learning.retrain_settle_max).count();
  predictions_per_object = static_cast<int64_t>(learning.predictions_per_object);
  model_retention = static_cast<int64_t>(learning.model_retention);
  training_time_limit_seconds =
      std::chrono::duration_cast<std::chrono::seconds>(learning.time_limit).count();
  auth = AuthModeName(options.auth);
}

absl::StatusOr<ServerConfig> ResolveSettings(const ServerSettings& settings) {
  auto invalid = [](auto... parts) { return absl::InvalidArgumentError(absl::StrCat(parts...)); };
  ServerConfig config;
  ServerOptions& options = config.options;
  options = settings.options;
  options.data_dir = settings.data_dir;
  options.pg_log = settings.pg_log;
  options.admin_token_file = settings.admin_token_file;
  options.tls_cert = settings.tls_cert;
  options.tls_key = settings.tls_key;
  options.tls_client_ca = settings.tls_client_ca;
  ROAR_ASSIGN_OR_RETURN(options.auth, ParseAuthMode(settings.auth));
  ROAR_ASSIGN_OR_RETURN(options.lexicon.mode, ParseLexiconMode(settings.lexicon));
  options.lexicon.dir = settings.lexicon_dir;
  options.known_only = settings.known_only;
  if (options.known_only) {
    if (options.lexicon.mode == LexiconMode::kWordNet) {
      return invalid(
          "--known-only serves no object ROAR has never observed; it does not go "
          "with --lexicon wordnet");
    }
    options.lexicon.mode = LexiconMode::kOff;
  }
  if (options.lexicon.mode == LexiconMode::kWordNet) {
    // The files Lexicon::Open reads; reading them takes the start itself.
    const std::filesystem::path dir = options.lexicon.dir.empty()
                                          ? std::filesystem::path(learners::Lexicon::DefaultDir())
                                          : options.lexicon.dir;
    for (const char* file : {"index.noun", "data.noun"}) {
      if (!std::ifstream(dir / file)) {
        return invalid("--lexicon wordnet: cannot read WordNet's ", (dir / file).string(),
                       " (install the package wordnet-base, or name the directory of its files "
                       "with --lexicon-dir)");
      }
    }
  }

  LearningOptions& learning = options.learning;
  const std::vector<std::string> names = learners::LearnerNames();
  if (settings.learners == "off") {
    learning.learners.clear();
  } else if (settings.learners == "both") {
    learning.learners = names;
  } else if (std::find(names.begin(), names.end(), settings.learners) != names.end()) {
    learning.learners = {settings.learners};
  } else {
    return invalid("--learners: expected off, both or one of ", absl::StrJoin(names, ", "),
                   ", got '", settings.learners, "'");
  }
  if (settings.retrain_after_observations < 0) {
    return invalid("--retrain-after-observations must not be negative");
  }
  if (settings.retrain_after_seconds < 0) return invalid("--retrain-after must not be negative");
  for (const auto& [flag, value] :
       {std::pair{"--retrain-settle", settings.retrain_settle_seconds},
        std::pair{"--retrain-settle-max", settings.retrain_settle_max_seconds}}) {
    if (!(value >= 0 && value <= 86400)) {
      return invalid(flag, " must be in [0, 86400] seconds, got ", value);
    }
  }
  if (settings.predictions_per_object < 1) {
    return invalid("--predictions-per-object must be at least 1");
  }
  if (settings.model_retention < 1) return invalid("--model-retention must be at least 1");
  for (const auto& [flag, value] : {std::pair{"--prediction-floor", learning.prediction_floor},
                                    std::pair{"--prediction-min-score",
                                              learning.prediction_min_score}}) {
    if (!(value >= 0 && value <= 1)) return invalid(flag, " must be in [0, 1], got ", value);
  }
  constexpr int64_t kHundredYears = 100LL * 365 * 24 * 3600;
  if (settings.training_time_limit_seconds < 0 ||
      settings.training_time_limit_seconds > kHundredYears) {
    return invalid("--training-time-limit must be in [0, 100 years] (", kHundredYears,
                   " s), got ", settings.training_time_limit_seconds);
  }
  learning.retrain_after_observations = static_cast<uint64_t>(settings.retrain_after_observations);
  learning.retrain_after = std::chrono::seconds(settings.retrain_after_seconds);
  learning.retrain_settle = std::chrono::milliseconds(
      static_cast<int64_t>(std::llround(settings.retrain_settle_seconds * 1000)));
  learning.retrain_settle_max = std::chrono::milliseconds(
      static_cast<int64_t>(std::llround(settings.retrain_settle_max_seconds * 1000)));
  learning.predictions_per_object = static_cast<size_t>(settings.predictions_per_object);
  learning.model_retention = static_cast<size_t>(settings.model_retention);
  learning.time_limit = std::chrono::seconds(settings.training_time_limit_seconds);
  ROAR_RETURN_IF_ERROR(ResolveTrainingCpus(learning.training_cpus).status());

  size_t colon = options.listen.rfind(':');
  if (colon == std::string::npos || colon == 0 || !IsPort(options.listen.substr(colon + 1))) {
    return invalid("--listen: expected HOST:PORT (port 0-65535), got '", options.listen, "'");
  }
  for (const auto& [flag, value] :
       {std::pair{"--db-connections", settings.db_connections},
        std::pair{"--max-batch", settings.max_batch}, std::pair{"--change-log", settings.change_log},
        std::pair{"--max-streams", settings.max_streams}}) {
    if (value < 1) return invalid(flag, " must be at least 1");
  }
  options.db_connections = static_cast<size_t>(settings.db_connections);
  if (!(settings.write_retry_seconds >= 0 && settings.write_retry_seconds <= 3600)) {
    return invalid("--write-retry must be in [0, 3600] seconds, got ", settings.write_retry_seconds);
  }
  options.write_retry = std::chrono::milliseconds(
      static_cast<int64_t>(std::llround(settings.write_retry_seconds * 1000)));
  options.max_batch = static_cast<size_t>(settings.max_batch);
  options.change_log_capacity = static_cast<size_t>(settings.change_log);
  options.max_streams = static_cast<size_t>(settings.max_streams);
  if (settings.drain_seconds < 0) return invalid("--drain-seconds must not be negative");
  if (settings.drain_notice_ms < 0 || settings.drain_notice_ms > 600000) {
    return invalid("--drain-notice-ms must be in [0, 600000]");
  }
  config.drain_grace = std::chrono::seconds(settings.drain_seconds);
  config.drain_notice = std::chrono::milliseconds(settings.drain_notice_ms);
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
  ROAR_RETURN_IF_ERROR(CheckTlsFiles(options));
  if (!settings.replication_password_file.empty()) {
    std::ifstream in(settings.replication_password_file);
    if (!in || !std::getline(in, options.replication_password) ||
        options.replication_password.empty()) {
      return invalid("--replication-password-file: cannot read a password from '",
                     settings.replication_password_file, "'");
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
  return config;
}

}  // namespace roar::server
