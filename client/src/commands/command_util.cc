// The global options, the client they make, failure reports and printing shared by the
// commands of roar.
#include "command_util.h"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "cli_util.h"
#include "roar/common/command.h"

namespace roar::cli {
namespace {

namespace v1 = roar::v1;

// The contents of a file named by a flag; exits 2 naming it when unreadable.
std::string ReadFlagFile(const char* flag, const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::cerr << "roar: " << flag << ": cannot read '" << path << "'\n";
    std::exit(roar::cli::kExitUsage);
  }
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace

int Fail(const absl::Status& status) { return FailWith(kProgram, status, ExitCodeFor(status)); }

int Usage(const absl::Status& status) { return FailWith(kProgram, status, kExitUsage); }

void AddGlobal(ArgParser& p, Global& g) {
  p.Option("server", &g.server, "ADDR", "ROAR server address (host:port)")
      .Flag("json", &g.json, "print JSON for scripts instead of tables")
      .Option("timeout-ms", &g.timeout_ms, "MS",
              "deadline of each call (default 5000; sites add/remove/resume 60000; import 5000 "
              "+ 2 per observation of a batch)")
      .Option("token-file", &g.token_file, "FILE",
              "bearer token to send (first line of FILE; or $ROAR_TOKEN)")
      .Flag("tls", &g.tls, "connect with TLS (implied by the --tls-* files)")
      .Option("tls-ca", &g.tls_ca, "FILE", "TLS: PEM CA to check the server against")
      .Option("tls-cert", &g.tls_cert, "FILE", "mutual TLS: this client's PEM certificate")
      .Option("tls-key", &g.tls_key, "FILE", "mutual TLS: this client's PEM private key")
      .Option("tls-server-name", &g.tls_server_name, "NAME",
              "TLS: the name the server's certificate carries (default: the address's host)");
}

roar::Client MakeClient(const Global& g, int64_t default_ms) {
  roar::ClientOptions options;
  options.address = g.server;
  options.deadline = std::chrono::milliseconds(g.timeout_ms > 0 ? g.timeout_ms : default_ms);
  // An explicit --timeout-ms is every call's deadline.
  if (g.timeout_ms > 0) options.admin_deadline = options.deadline;
  if (!g.token_file.empty()) {
    std::string text = ReadFlagFile("--token-file", g.token_file);
    options.token = text.substr(0, text.find_first_of("\r\n"));
    if (options.token.empty()) {
      std::cerr << "roar: --token-file: '" << g.token_file << "' holds no token\n";
      std::exit(roar::cli::kExitUsage);
    }
  } else if (const char* env = std::getenv("ROAR_TOKEN"); env != nullptr) {
    options.token = env;
  }
  options.tls = g.tls || !g.tls_ca.empty() || !g.tls_cert.empty() || !g.tls_key.empty();
  if (!g.tls_ca.empty()) options.tls_ca_pem = ReadFlagFile("--tls-ca", g.tls_ca);
  if (g.tls_cert.empty() != g.tls_key.empty()) {
    std::cerr << "roar: --tls-cert and --tls-key go together\n";
    std::exit(roar::cli::kExitUsage);
  }
  if (!g.tls_cert.empty()) options.tls_cert_pem = ReadFlagFile("--tls-cert", g.tls_cert);
  if (!g.tls_key.empty()) options.tls_key_pem = ReadFlagFile("--tls-key", g.tls_key);
  options.tls_server_name = g.tls_server_name;
  return roar::Client(options);
}

std::string User() {
  const char* u = std::getenv("USER");
  char host[256] = "";
  ::gethostname(host, sizeof host - 1);
  return absl::StrCat(u != nullptr && *u ? u : "user", "@", host[0] ? host : "localhost");
}

const char* SourceName(v1::Source s) {
  switch (s) {
    case v1::SOURCE_MANUAL:
      return "manual";
    case v1::SOURCE_DOMAIN:
      return "domain";
    case v1::SOURCE_TEXT:
      return "text";
    case v1::SOURCE_EXECUTION:
      return "execution";
    case v1::SOURCE_IMPORT:
      return "import";
    default:
      return "?";
  }
}

bool ParseSourceName(const std::string& name, v1::Source* out) {
  for (v1::Source s : {v1::SOURCE_MANUAL, v1::SOURCE_DOMAIN, v1::SOURCE_TEXT, v1::SOURCE_EXECUTION,
                       v1::SOURCE_IMPORT}) {
    if (name == SourceName(s)) {
      *out = s;
      return true;
    }
  }
  return false;
}

std::string Provenance(v1::Provenance p, int64_t model) {
  switch (p) {
    case v1::PROVENANCE_KNOWN:
      return "known";
    case v1::PROVENANCE_INFERRED:
      return absl::StrCat("inferred (model ", model, ")");
    default:
      return "unknown";
  }
}

std::string Evidence(const v1::EvidenceSummary& e) {
  std::vector<std::string> parts;
  for (const auto& s : e.sources())
    parts.push_back(absl::StrCat(SourceName(s.source()), " x", s.count()));
  return absl::StrJoin(parts, ", ");
}

bool ParseUnit(const std::string& field, const std::string& text, double* out, std::string* error) {
  char* end = nullptr;
  double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v) || v < 0 || v > 1) {
    *error = absl::StrCat(field, " '", text, "' is not a number in [0, 1]");
    return false;
  }
  *out = v;
  return true;
}

void PrintMatches(const google::protobuf::RepeatedPtrField<v1::ObjectMatch>& matches) {
  Table t({"object", "rank", "evidence"});
  for (const auto& m : matches) {
    std::vector<std::string> ev;
    for (const auto& e : m.evidence()) {
      ev.push_back(absl::StrCat(e.predicate(), " ", Fixed(e.score(), 2), "/",
                                Fixed(e.confidence(), 2),
                                e.provenance() == v1::PROVENANCE_INFERRED ? " inferred" : ""));
    }
    t.Add({m.object(), Fixed(m.rank()), absl::StrJoin(ev, ", ")});
  }
  std::cout << t.Render();
}

int ListEntities(Global& g, v1::EntityKind kind, const std::string& prefix) {
  auto client = MakeClient(g);
  v1::ListEntitiesRequest req;
  req.set_kind(kind);
  req.set_prefix(prefix);
  std::vector<std::string> names;
  do {
    auto page = client.ListEntities(req);
    if (!page.ok()) return Fail(page.status());
    names.insert(names.end(), page->names().begin(), page->names().end());
    req.set_page_token(page->next_page_token());
  } while (!req.page_token().empty());
  if (g.json) {
    v1::ListEntitiesResponse all;
    for (auto& n : names) all.add_names(n);
    std::cout << roar::cli::ToJson(all) << "\n";
  } else {
    for (const auto& n : names) std::cout << n << "\n";
  }
  return roar::cli::kExitOk;
}

}  // namespace roar::cli
