// The server's settings: names of the modes, the training processors, and
// the checks of the TLS files.
#include "roar/server/options.h"

#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/x509.h>
#include <sched.h>

#include <cerrno>
#include <charconv>
#include <cstring>
#include <fstream>
#include <memory>
#include <set>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "roar/common/status.h"

namespace roar::server {
namespace {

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

}  // namespace roar::server
