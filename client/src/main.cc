// roar: the command-line client of the ROAR server.
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <iostream>
#include <sstream>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "cli_util.h"
#include "roar/client/client.h"
#include "roar/common/args.h"
#include "roar/common/reliability_plot.h"

namespace {

using roar::cli::ArgParser;
using roar::cli::Fixed;
using roar::cli::Table;
namespace v1 = roar::v1;

struct Global {
  std::string server = "127.0.0.1:50051";
  bool json = false;
  // 0: each command's default (kDefaultTimeoutMs; longer for those that wait
  // on peers or write large batches).
  int64_t timeout_ms = 0;
  std::string token_file;
  bool tls = false;
  std::string tls_ca, tls_cert, tls_key, tls_server_name;
};

// Global options that take a value (the command is found after them).
const std::set<std::string> kGlobalValueOptions = {
    "--server", "--timeout-ms", "--token-file", "--tls-ca", "--tls-cert", "--tls-key",
    "--tls-server-name"};

using Args = std::span<const std::string>;

constexpr int64_t kDefaultTimeoutMs = 5000;

int Fail(const absl::Status& status) {
  std::cerr << "roar: " << status.message() << "\n";
  return roar::cli::ExitCodeFor(status);
}

int Usage(const absl::Status& status) {
  std::cerr << "roar: " << status.message() << "\n";
  return roar::cli::kExitUsage;
}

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

// Parses a command's arguments; returns an exit code to stop with, or -1.
int ParseOrExit(ArgParser& p, Args args) {
  auto parsed = p.Parse(args);
  if (!parsed.ok()) return Usage(parsed.status());
  if (parsed->help) {
    std::cout << p.Help();
    return roar::cli::kExitOk;
  }
  return -1;
}

// A client of the server; its calls' deadline is --timeout-ms, or
// `default_ms` without it.
roar::Client MakeClient(const Global& g, int64_t default_ms = kDefaultTimeoutMs) {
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

// ---------------------------------------------------------------- commands

int CmdHealth(Global& g, Args args) {
  std::string service;
  ArgParser p("roar health", "[SERVICE]",
              "Asks the server's grpc.health.v1 service whether it serves.");
  AddGlobal(p, g);
  p.Positional("SERVICE", &service, "service name (default: the whole server)", false);
  if (int rc = ParseOrExit(p, args); rc >= 0) return rc;
  auto status = MakeClient(g).Health(service);
  if (!status.ok()) return Fail(status.status());
  const char* name = roar::ServingStatusName(*status);
  if (g.json) {
    std::cout << "{\"server\":\"" << g.server << "\",\"status\":\"" << name << "\"}\n";
  } else {
    std::cout << g.server << ": " << name << "\n";
  }
  return *status == roar::ServingStatus::kServing ? roar::cli::kExitOk : roar::cli::kExitServer;
}

int CmdAffordances(Global& g, Args args) {
  v1::GetAffordancesRequest req;
  std::string object;
  bool known_only = false;
  double min_score = std::nan(""), min_confidence = 0;
  ArgParser p("roar affordances", "OBJECT [--known-only]",
              "Lists every affordance ROAR has for an object: known facts first, then the\n"
              "active model's predictions.");
  AddGlobal(p, g);
  p.Positional("OBJECT", &object, "the object, e.g. banana")
      .Flag("known-only", &known_only, "leave out inferred affordances")
      .Option("min-score", &min_score, "X",
              "only scores >= X (default: every fact, and predictions >= 0.5; below 0.5 the\n"
              "candidates are listed too)")
      .Option("min-confidence", &min_confidence, "X", "only confidences >= X");
  if (int rc = ParseOrExit(p, args); rc >= 0) return rc;
  req.set_object(object);
  req.set_include_inferred(!known_only);
  if (!std::isnan(min_score)) req.set_min_score(min_score);
  req.set_min_confidence(min_confidence);
  auto r = MakeClient(g).GetAffordances(req);
  if (!r.ok()) return Fail(r.status());
  if (g.json) {
    std::cout << roar::cli::ToJson(*r) << "\n";
    return roar::cli::kExitOk;
  }
  Table t({"action", "role", "predicate", "score", "confidence", "provenance", "evidence"});
  for (const auto& a : r->affordances()) {
    t.Add({a.action(), a.role(), a.predicate().empty() ? "-" : a.predicate(), Fixed(a.score()),
           Fixed(a.confidence()), Provenance(a.provenance(), a.model_version()),
           Evidence(a.evidence())});
  }
  std::cout << r->object() << ": " << r->affordances_size() << " affordance"
            << (r->affordances_size() == 1 ? "" : "s") << "\n";
  if (!t.empty()) std::cout << t.Render();
  return roar::cli::kExitOk;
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

int CmdObjects(Global& g, Args args) {
  std::vector<std::string> with, among;
  bool known_only = false;
  double min_score = 0.5, min_confidence = 0, min_inferred_score = std::nan("");
  int limit = 0;
  std::string prefix;
  ArgParser p("roar objects", "[--with PRED,...] [--among OBJ,...]",
              "Finds the objects holding every given predicate, ranked; without --with,\n"
              "lists the objects ROAR knows.");
  AddGlobal(p, g);
  p.Option("with", &with, "PRED,...", "predicates every object must hold (e.g. cutWith)")
      .Option("among", &among, "OBJ,...", "consider only these objects")
      .Flag("known-only", &known_only, "count known facts only")
      .Option("min-score", &min_score, "X", "a predicate is held with score >= X")
      .Option("min-inferred-score", &min_inferred_score, "P",
              "an inferred predicate is held with probability >= P (default: --min-score;\n"
              "below 0.5 admits candidates, ranked last)")
      .Option("min-confidence", &min_confidence, "X", "... and confidence >= X")
      .Option("limit", &limit, "N", "at most N objects (0: all)")
      .Option("prefix", &prefix, "TEXT", "without --with: only names starting with TEXT");
  if (int rc = ParseOrExit(p, args); rc >= 0) return rc;
  if (with.empty()) return ListEntities(g, v1::ENTITY_KIND_OBJECT, prefix);
  v1::FindObjectsRequest req;
  for (auto& w : with) req.add_predicates(w);
  for (auto& a : among) req.add_among(a);
  req.set_min_score(min_score);
  if (!std::isnan(min_inferred_score)) req.set_min_inferred_score(min_inferred_score);
  req.set_min_confidence(min_confidence);
  req.set_include_inferred(!known_only);
  req.set_limit(static_cast<uint32_t>(std::max(0, limit)));
  auto r = MakeClient(g).FindObjects(req);
  if (!r.ok()) return Fail(r.status());
  if (g.json) {
    std::cout << roar::cli::ToJson(*r) << "\n";
    return roar::cli::kExitOk;
  }
  std::cout << r->matches_size() << " object" << (r->matches_size() == 1 ? "" : "s") << " with "
            << absl::StrJoin(with, ", ") << "\n";
  if (r->matches_size() > 0) PrintMatches(r->matches());
  if (!r->unknown_objects().empty()) {
    std::cout << "unknown to ROAR: " << absl::StrJoin(r->unknown_objects(), ", ") << "\n";
  }
  return roar::cli::kExitOk;
}

int CmdSubstitutes(Global& g, Args args) {
  std::string object;
  std::vector<std::string> scene, require;
  bool known_only = false;
  double min_score = 0.5, min_confidence = 0, min_inferred_score = std::nan("");
  int limit = 0;
  ArgParser p("roar substitutes", "OBJECT --scene OBJ,...",
              "Finds scene objects that can replace a missing one: those holding every\n"
              "predicate it holds (or --require), ranked by score x confidence.");
  AddGlobal(p, g);
  p.Positional("OBJECT", &object, "the missing object, e.g. spoon")
      .Option("scene", &scene, "OBJ,...", "the objects present in the scene")
      .Option("require", &require, "PRED,...", "required predicates (default: all of OBJECT's)")
      .Flag("known-only", &known_only, "count known facts only")
      .Option("min-score", &min_score, "X", "a predicate is held with score >= X")
      .Option("min-inferred-score", &min_inferred_score, "P",
              "an inferred predicate is held with probability >= P (default: --min-score;\n"
              "below 0.5 admits candidates, ranked last)")
      .Option("min-confidence", &min_confidence, "X", "... and confidence >= X")
      .Option("limit", &limit, "N", "at most N substitutes (0: all)");
  if (int rc = ParseOrExit(p, args); rc >= 0) return rc;
  if (scene.empty()) return Usage(absl::InvalidArgumentError("--scene is required (see --help)"));
  v1::FindSubstitutesRequest req;
  req.set_missing_object(object);
  for (auto& s : scene) req.add_scene_objects(s);
  for (auto& r : require) req.add_required_predicates(r);
  req.set_min_score(min_score);
  if (!std::isnan(min_inferred_score)) req.set_min_inferred_score(min_inferred_score);
  req.set_min_confidence(min_confidence);
  req.set_include_inferred(!known_only);
  req.set_limit(static_cast<uint32_t>(std::max(0, limit)));
  auto r = MakeClient(g).FindSubstitutes(req);
  if (!r.ok()) return Fail(r.status());
  if (g.json) {
    std::cout << roar::cli::ToJson(*r) << "\n";
    return roar::cli::kExitOk;
  }
  std::cout << "substitutes for " << object << " (needs "
            << absl::StrJoin(r->required_predicates(), ", ") << "): " << r->substitutes_size()
            << "\n";
  if (r->substitutes_size() > 0) PrintMatches(r->substitutes());
  for (const auto& rej : r->rejected()) {
    std::vector<std::string> lacks;
    for (uint32_t k : rej.missing()) {
      if (k < static_cast<uint32_t>(r->required_predicates_size()))
        lacks.push_back(r->required_predicates(k));
    }
    std::cout << "  " << rej.object() << " lacks " << absl::StrJoin(lacks, ", ") << "\n";
  }
  if (!r->unmet_predicates().empty()) {
    std::cout << "no scene object holds " << absl::StrJoin(r->unmet_predicates(), ", ") << "\n";
  }
  if (!r->unknown_scene_objects().empty()) {
    std::cout << "unknown to ROAR: " << absl::StrJoin(r->unknown_scene_objects(), ", ") << "\n";
  }
  return roar::cli::kExitOk;
}

int CmdScore(Global& g, Args args) {
  std::string object, action, role;
  bool known_only = false;
  ArgParser p("roar score", "OBJECT ACTION ROLE",
              "Score, confidence and provenance of one (object, action, role) cell.");
  AddGlobal(p, g);
  p.Positional("OBJECT", &object, "object")
      .Positional("ACTION", &action, "action")
      .Positional("ROLE", &role, "role (\"null\" for the action's main role)")
      .Flag("known-only", &known_only, "ignore inferred scores");
  if (int rc = ParseOrExit(p, args); rc >= 0) return rc;
  v1::ScoreRelationsRequest req;
  auto* c = req.add_cells();
  c->set_object(object);
  c->set_action(action);
  c->set_role(role);
  req.set_include_inferred(!known_only);
  auto r = MakeClient(g).ScoreRelations(req);
  if (!r.ok()) return Fail(r.status());
  if (g.json) {
    std::cout << roar::cli::ToJson(*r) << "\n";
    return roar::cli::kExitOk;
  }
  const auto& s = r->scores(0);
  Table t({"object", "action", "role", "predicate", "score", "confidence", "provenance"});
  t.Add({object, action, role, s.predicate().empty() ? "-" : s.predicate(), Fixed(s.score()),
         Fixed(s.confidence()), Provenance(s.provenance(), s.model_version())});
  std::cout << t.Render();
  return roar::cli::kExitOk;
}

int CmdObserve(Global& g, Args args) {
  std::string object, action, role, score_text, source = "manual", predicate, author = User(),
                                                request_id;
  double weight = 1;
  ArgParser p("roar observe", "OBJECT ACTION ROLE SCORE",
              "Records one observation (evidence) of an (object, action, role) cell.");
  AddGlobal(p, g);
  p.Positional("OBJECT", &object, "object")
      .Positional("ACTION", &action, "action")
      .Positional("ROLE", &role, "role (\"null\" for the action's main role)")
      .Positional("SCORE", &score_text, "score in [0, 1]")
      .Option("source", &source, "S", "manual, domain, text, execution or import")
      .Option("weight", &weight, "W", "weight > 0 of this observation")
      .Option("predicate", &predicate, "NAME",
              "define the predicate of (ACTION, ROLE) if it has none")
      .Option("author", &author, "WHO", "who observed it")
      .Option("request-id", &request_id, "ID", "idempotency key (default: a new one)");
  if (int rc = ParseOrExit(p, args); rc >= 0) return rc;
  v1::ObserveRequest req;
  auto* o = req.add_observations();
  double score = 0;
  std::string error;
  if (!ParseUnit("SCORE", score_text, &score, &error))
    return Usage(absl::InvalidArgumentError(error));
  v1::Source src;
  if (!ParseSourceName(source, &src)) {
    return Usage(absl::InvalidArgumentError(absl::StrCat(
        "--source '", source, "' is not one of manual, domain, text, execution, import")));
  }
  o->set_object(object);
  o->set_action(action);
  o->set_role(role);
  o->set_score(score);
  o->set_weight(weight);
  o->set_source(src);
  o->set_author(author);
  o->set_predicate(predicate);
  req.set_request_id(request_id);
  auto r = MakeClient(g).Observe(req);
  if (!r.ok()) return Fail(r.status());
  if (g.json) {
    std::cout << roar::cli::ToJson(*r) << "\n";
  } else {
    std::cout << (r->replayed() ? "already stored as " : "stored as ") << r->keys(0).site() << "/"
              << r->keys(0).id() << "\n";
  }
  return roar::cli::kExitOk;
}

int CmdImport(Global& g, Args args) {
  std::string file, source = "import", author = User();
  int batch = 500;
  ArgParser p("roar import", "FILE.csv",
              "Imports observations from a CSV file with a header line naming its columns:\n"
              "object, action, preposition (or role), score, and optionally predicate,\n"
              "weight, source. Importing the same file again stores nothing new.");
  AddGlobal(p, g);
  p.Positional("FILE", &file, "the CSV file")
      .Option("source", &source, "S", "source of rows without a source column")
      .Option("author", &author, "WHO", "author of the observations")
      .Option("batch", &batch, "N", "observations per request");
  if (int rc = ParseOrExit(p, args); rc >= 0) return rc;
  if (batch < 1) return Usage(absl::InvalidArgumentError("--batch must be at least 1"));
  v1::Source default_source;
  if (!ParseSourceName(source, &default_source)) {
    return Usage(absl::InvalidArgumentError(absl::StrCat("--source '", source, "' is unknown")));
  }
  std::string contents;
  auto records = roar::cli::ReadCsv(file, &contents);
  if (!records.ok()) return Fail(records.status());
  if (records->empty()) return Fail(absl::InvalidArgumentError(absl::StrCat(file, ": empty file")));
  std::map<std::string, int> col;
  const auto& header = records->front();
  for (size_t i = 0; i < header.fields.size(); ++i) {
    std::string name = header.fields[i];
    for (auto& ch : name) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (name == "role") name = "preposition";
    static const std::set<std::string> kKnown = {"object", "action", "preposition", "predicate",
                                                 "score",  "weight", "source"};
    if (!kKnown.count(name)) {
      return Fail(absl::InvalidArgumentError(absl::StrCat(
          file, ":", header.line, ": unknown column '", header.fields[i],
          "' (expected object, action, preposition or role, score, predicate, weight, source)")));
    }
    col[name] = static_cast<int>(i);
  }
  for (const char* required : {"object", "action", "preposition", "score"}) {
    if (!col.count(required)) {
      return Fail(absl::InvalidArgumentError(
          absl::StrCat(file, ":", header.line, ": missing column '", required, "'")));
    }
  }
  std::vector<v1::Observation> obs;
  std::vector<int> lines;
  for (size_t r = 1; r < records->size(); ++r) {
    const auto& rec = (*records)[r];
    auto get = [&](const char* name) -> std::string {
      auto it = col.find(name);
      if (it == col.end() || it->second >= static_cast<int>(rec.fields.size())) return "";
      return rec.fields[it->second];
    };
    if (rec.fields.size() != header.fields.size()) {
      return Fail(absl::InvalidArgumentError(
          absl::StrCat(file, ":", rec.line, ": ", rec.fields.size(), " fields, the header has ",
                       header.fields.size())));
    }
    v1::Observation o;
    o.set_object(get("object"));
    o.set_action(get("action"));
    o.set_role(get("preposition"));
    for (const auto& [field, value] : {std::pair<const char*, std::string>{"object", o.object()},
                                       {"action", o.action()},
                                       {"preposition", o.role()}}) {
      if (value.empty()) {
        return Fail(
            absl::InvalidArgumentError(absl::StrCat(file, ":", rec.line, ": empty ", field)));
      }
    }
    double score = 0;
    std::string error;
    if (!ParseUnit("score", get("score"), &score, &error)) {
      return Fail(absl::InvalidArgumentError(absl::StrCat(file, ":", rec.line, ": ", error)));
    }
    o.set_score(score);
    if (std::string w = get("weight"); !w.empty()) {
      char* end = nullptr;
      double v = std::strtod(w.c_str(), &end);
      if (end != w.c_str() + w.size() || !std::isfinite(v) || v <= 0) {
        return Fail(absl::InvalidArgumentError(
            absl::StrCat(file, ":", rec.line, ": weight '", w, "' is not a number > 0")));
      }
      o.set_weight(v);
    }
    v1::Source src = default_source;
    if (std::string s = get("source"); !s.empty() && !ParseSourceName(s, &src)) {
      return Fail(absl::InvalidArgumentError(
          absl::StrCat(file, ":", rec.line, ": source '", s, "' is unknown")));
    }
    o.set_source(src);
    o.set_predicate(get("predicate"));
    o.set_author(author);
    obs.push_back(std::move(o));
    lines.push_back(rec.line);
  }
  // A batch is one transaction; a large one under load needs more than the
  // default 5 s.
  auto client = MakeClient(g, kDefaultTimeoutMs + 2 * static_cast<int64_t>(batch));
  uint64_t hash = roar::cli::Fnv1a(contents + "\n" + source);
  size_t stored = 0, replayed = 0;
  size_t batches = (obs.size() + batch - 1) / batch;
  for (size_t b = 0; b < batches; ++b) {
    v1::ObserveRequest req;
    char id[64];
    std::snprintf(id, sizeof id, "import-%016llx-%zu", static_cast<unsigned long long>(hash), b);
    req.set_request_id(id);
    size_t begin = b * batch, end = std::min(obs.size(), begin + batch);
    for (size_t i = begin; i < end; ++i) *req.add_observations() = obs[i];
    auto r = client.Observe(req);
    // The server may have stored a batch it answered too late: sending it
    // again with its request id stores it at most once.
    for (int again = 0; again < 2 && r.status().code() == absl::StatusCode::kDeadlineExceeded;
         ++again) {
      std::cerr << "roar: batch " << b + 1 << " of " << batches
                << " timed out (the server may still store it); sending it again\n";
      r = client.Observe(req);
    }
    if (!r.ok()) {
      std::string msg(r.status().message());
      // Name the file line of an observation the server rejected.
      if (auto pos = msg.find("observations["); pos != std::string::npos) {
        size_t idx = std::strtoul(msg.c_str() + pos + 13, nullptr, 10);
        if (begin + idx < lines.size()) {
          return Fail(absl::Status(r.status().code(),
                                   absl::StrCat(file, ":", lines[begin + idx], ": ", msg)));
        }
      }
      std::cerr << "roar: " << stored + replayed << " of " << obs.size()
                << " observations were stored before the error\n";
      return Fail(r.status());
    }
    (r->replayed() ? replayed : stored) += end - begin;
    if (batches > 1) {
      std::cerr << "imported " << end << "/" << obs.size() << " observations\r" << std::flush;
    }
  }
  if (batches > 1) std::cerr << "\n";
  if (g.json) {
    std::cout << "{\"file\":\"" << file << "\",\"observations\":" << obs.size()
              << ",\"stored\":" << stored << ",\"already_stored\":" << replayed << "}\n";
  } else {
    std::cout << "imported " << obs.size() << " observations from " << file << " (" << stored
              << " new, " << replayed << " already stored)\n";
  }
  return roar::cli::kExitOk;
}

int CmdFeatures(Global& g, Args args) {
  std::string verb;
  std::vector<std::string> rest;
  bool replace = false;
  ArgParser p("roar features", "import FILE.csv | show OBJECT...",
              "Object feature vectors. `import` reads a CSV whose header is\n"
              "object,FEATURE1,FEATURE2,... (one object per line, empty cells skipped);\n"
              "`show` prints the features of objects.");
  AddGlobal(p, g);
  p.Positional("VERB", &verb, "import or show")
      .Rest("ARGS", &rest, "file or objects")
      .Flag("replace", &replace, "import: remove features not in the file");
  if (int rc = ParseOrExit(p, args); rc >= 0) return rc;
  auto client = MakeClient(g);
  if (verb == "show") {
    if (rest.empty()) return Usage(absl::InvalidArgumentError("features show: name an object"));
    v1::GetFeaturesRequest req;
    for (auto& o : rest) req.add_objects(o);
    auto r = client.GetFeatures(req);
    if (!r.ok()) return Fail(r.status());
    if (g.json) {
      std::cout << roar::cli::ToJson(*r) << "\n";
    } else {
      Table t({"object", "feature", "value"});
      for (const auto& o : r->objects()) {
        std::map<std::string, double> sorted(o.features().begin(), o.features().end());
        for (const auto& [f, v] : sorted) t.Add({o.object(), f, Fixed(v, 4)});
      }
      std::cout << t.Render();
      if (!r->unknown_objects().empty()) {
        std::cout << "unknown to ROAR: " << absl::StrJoin(r->unknown_objects(), ", ") << "\n";
      }
    }
    return r->unknown_objects().empty() ? roar::cli::kExitOk : roar::cli::kExitNotFound;
  }
  if (verb != "import" || rest.size() != 1) {
    return Usage(
        absl::InvalidArgumentError("usage: roar features import FILE.csv | show OBJECT..."));
  }
  const std::string& file = rest[0];
  auto records = roar::cli::ReadCsv(file, nullptr);
  if (!records.ok()) return Fail(records.status());
  if (records->size() < 2 || records->front().fields.size() < 2) {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat(file, ": expected a header object,FEATURE,... and at least one row")));
  }
  const auto& header = records->front().fields;
  size_t objects = 0, values = 0;
  for (size_t r = 1; r < records->size(); ++r) {
    const auto& rec = (*records)[r];
    if (rec.fields.size() != header.size()) {
      return Fail(
          absl::InvalidArgumentError(absl::StrCat(file, ":", rec.line, ": ", rec.fields.size(),
                                                  " fields, the header has ", header.size())));
    }
    v1::SetFeaturesRequest req;
    req.set_object(rec.fields[0]);
    req.set_replace(replace);
    for (size_t c = 1; c < header.size(); ++c) {
      const std::string& cell = rec.fields[c];
      if (cell.empty()) continue;
      char* end = nullptr;
      double v = std::strtod(cell.c_str(), &end);
      if (end != cell.c_str() + cell.size() || !std::isfinite(v)) {
        return Fail(absl::InvalidArgumentError(
            absl::StrCat(file, ":", rec.line, ": ", header[c], " '", cell, "' is not a number")));
      }
      (*req.mutable_features())[header[c]] = v;
      ++values;
    }
    auto res = client.SetFeatures(req);
    if (!res.ok()) {
      return Fail(absl::Status(
          res.status().code(),
          absl::StrCat(file, ":", rec.line, ": ", std::string(res.status().message()))));
    }
    ++objects;
  }
  std::cout << "set " << values << " features of " << objects << " objects from " << file << "\n";
  return roar::cli::kExitOk;
}

int CmdPredicates(Global& g, Args args) {
  std::vector<std::string> rest;
  ArgParser p("roar predicates", "[define ACTION ROLE NAME]",
              "Lists the planning predicates, or defines (renames) one: (ACTION, ROLE) -> NAME.");
  AddGlobal(p, g);
  p.Rest("ARGS", &rest, "define ACTION ROLE NAME");
  if (int rc = ParseOrExit(p, args); rc >= 0) return rc;
  auto client = MakeClient(g);
  if (!rest.empty()) {
    if (rest[0] != "define" || rest.size() != 4) {
      return Usage(absl::InvalidArgumentError("usage: roar predicates define ACTION ROLE NAME"));
    }
    v1::DefinePredicateRequest req;
    req.mutable_predicate()->set_action(rest[1]);
    req.mutable_predicate()->set_role(rest[2]);
    req.mutable_predicate()->set_name(rest[3]);
    auto r = client.DefinePredicate(req);
    if (!r.ok()) return Fail(r.status());
    if (g.json) {
      std::cout << roar::cli::ToJson(*r) << "\n";
    } else {
      std::cout << (r->created() ? "defined " : "renamed to ") << rest[3] << " = (" << rest[1]
                << ", " << rest[2] << ")\n";
    }
    return roar::cli::kExitOk;
  }
  auto all = client.AllPredicates();
  if (!all.ok()) return Fail(all.status());
  if (g.json) {
    v1::ListPredicatesResponse out;
    for (auto& pr : *all) *out.add_predicates() = pr;
    std::cout << roar::cli::ToJson(out) << "\n";
    return roar::cli::kExitOk;
  }
  Table t({"predicate", "action", "role"});
  for (const auto& pr : *all) t.Add({pr.name(), pr.action(), pr.role()});
  std::cout << t.Render();
  return roar::cli::kExitOk;
}

int CmdList(Global& g, Args args) {
  std::string kind, prefix;
  ArgParser p("roar list", "objects|actions|roles [--prefix TEXT]", "Lists entity names.");
  AddGlobal(p, g);
  p.Positional("KIND", &kind, "objects, actions or roles")
      .Option("prefix", &prefix, "TEXT", "only names starting with TEXT");
  if (int rc = ParseOrExit(p, args); rc >= 0) return rc;
  if (kind == "objects") return ListEntities(g, v1::ENTITY_KIND_OBJECT, prefix);
  if (kind == "actions") return ListEntities(g, v1::ENTITY_KIND_ACTION, prefix);
  if (kind == "roles") return ListEntities(g, v1::ENTITY_KIND_ROLE, prefix);
  return Usage(absl::InvalidArgumentError(
      absl::StrCat("unknown kind '", kind, "' (objects, actions or roles)")));
}

int CmdWatch(Global& g, Args args) {
  int64_t from = 0;
  std::string instance;
  int64_t count = 0;
  ArgParser p("roar watch", "[--from REVISION]",
              "Streams changes (new facts, activated models, predicates, features) until\n"
              "interrupted; one line per change.");
  AddGlobal(p, g);
  p.Option("from", &from, "REVISION", "resume after this revision (0: from now on)")
      .Option("instance", &instance, "ID", "server instance the revision belongs to")
      .Option("count", &count, "N", "stop after N changes (0: never)");
  if (int rc = ParseOrExit(p, args); rc >= 0) return rc;
  if (from < 0) return Usage(absl::InvalidArgumentError("--from must be >= 0"));
  // Signals are taken by a waiter thread (blocked everywhere else, also in the
  // threads gRPC starts later), which cancels the stream on SIGINT/SIGTERM.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGUSR1);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  auto client = MakeClient(g);
  v1::WatchAffordancesRequest req;
  req.set_from_revision(static_cast<uint64_t>(from));
  req.set_server_instance(instance);
  auto stream = client.Watch(req);
  std::atomic<bool> stopped{false};
  std::thread waiter([&] {
    int sig = 0;
    sigwait(&signals, &sig);
    if (sig != SIGUSR1) {
      stopped = true;
      stream->Cancel();
    }
  });
  static const std::map<int, const char*> kKinds = {{v1::CHANGE_KIND_HELLO, "hello"},
                                                    {v1::CHANGE_KIND_FACTS, "facts"},
                                                    {v1::CHANGE_KIND_MODEL, "model"},
                                                    {v1::CHANGE_KIND_PREDICATES, "predicates"},
                                                    {v1::CHANGE_KIND_FEATURES, "features"},
                                                    {v1::CHANGE_KIND_REMOVED, "removed"}};
  v1::AffordanceChange change;
  int64_t seen = 0;
  while (stream->Next(&change)) {
    if (g.json) {
      std::cout << roar::cli::ToJson(change) << std::endl;
    } else {
      auto kind = kKinds.find(change.kind());
      std::cout << "revision " << change.revision() << " "
                << (kind == kKinds.end() ? "change" : kind->second);
      if (change.kind() == v1::CHANGE_KIND_HELLO) {
        std::cout << " (instance " << change.server_instance() << ")";
      }
      if (!change.object().empty()) std::cout << " " << change.object();
      if (change.kind() == v1::CHANGE_KIND_FACTS) {
        std::vector<std::string> preds;
        for (const auto& a : change.affordances()) {
          preds.push_back(a.predicate().empty() ? absl::StrCat(a.action(), "/", a.role())
                                                : a.predicate());
        }
        std::cout << ": " << absl::StrJoin(preds, ", ");
      }
      if (change.kind() == v1::CHANGE_KIND_MODEL)
        std::cout << " version " << change.model_version();
      std::cout << std::endl;
    }
    if (change.kind() != v1::CHANGE_KIND_HELLO && count > 0 && ++seen >= count) {
      stopped = true;
      stream->Cancel();
    }
  }
  absl::Status s = stream->Finish();
  pthread_kill(waiter.native_handle(), SIGUSR1);
  waiter.join();
  if (stopped) return roar::cli::kExitOk;
  return s.ok() ? roar::cli::kExitOk : Fail(s);
}

// The failure of a site administration call; a deadline passed says that
// the server may still finish it.
int FailAdmin(const absl::Status& status, const std::string& what) {
  if (status.code() == absl::StatusCode::kDeadlineExceeded) {
    std::cerr << "roar: gave up waiting for the server to " << what
              << "; it may still finish: see `roar sites list` (running the same command again "
                 "is safe)\n";
  }
  return Fail(status);
}

int CmdSites(Global& g, Args args) {
  std::vector<std::string> rest;
  std::string dsn;
  const char* usage = "list | add NAME --dsn URI | remove NAME | resume NAME";
  ArgParser p("roar sites", usage,
              "This site's peers: the sites whose evidence it receives by PostgreSQL logical\n"
              "replication. `add` checks the peer, creates its replication slot and subscribes\n"
              "(copying its evidence; adding it again with the same DSN changes nothing);\n"
              "`list` shows each subscription's state, lag and current error, and warnings;\n"
              "`resume` restarts a subscription stopped on a row it could not apply, once the\n"
              "cause is fixed; `remove` unsubscribes (what was received stays).");
  AddGlobal(p, g);
  p.Rest("ARGS", &rest, "list, add NAME, remove NAME or resume NAME")
      .Option("dsn", &dsn, "URI",
              "add: the peer's database, as user roar_replication with its password");
  if (int rc = ParseOrExit(p, args); rc >= 0) return rc;
  auto client = MakeClient(g);
  const std::string verb = rest.empty() ? "list" : rest[0];
  if (verb == "add") {
    if (rest.size() != 2 || dsn.empty()) {
      return Usage(absl::InvalidArgumentError("usage: roar sites add NAME --dsn URI"));
    }
    v1::AddSiteRequest req;
    req.set_name(rest[1]);
    req.set_dsn(dsn);
    auto r = client.AddSite(req);
    if (!r.ok()) return FailAdmin(r.status(), "subscribe to site " + rest[1]);
    if (g.json) {
      std::cout << roar::cli::ToJson(*r) << "\n";
    } else {
      std::cout << "subscribed to site " << r->name() << " (" << r->state() << ", slot "
                << r->slot() << ")\n";
    }
    return roar::cli::kExitOk;
  }
  if (verb == "resume") {
    if (rest.size() != 2) return Usage(absl::InvalidArgumentError("usage: roar sites resume NAME"));
    v1::ResumeSiteRequest req;
    req.set_name(rest[1]);
    auto r = client.ResumeSite(req);
    if (!r.ok()) return FailAdmin(r.status(), "resume site " + rest[1]);
    if (g.json) {
      std::cout << roar::cli::ToJson(*r) << "\n";
    } else {
      std::cout << "resumed site " << r->name() << " (" << r->state() << ")\n";
    }
    return roar::cli::kExitOk;
  }
  if (verb == "remove") {
    if (rest.size() != 2) return Usage(absl::InvalidArgumentError("usage: roar sites remove NAME"));
    v1::RemoveSiteRequest req;
    req.set_name(rest[1]);
    auto r = client.RemoveSite(req);
    if (!r.ok()) return FailAdmin(r.status(), "remove site " + rest[1]);
    if (g.json) {
      std::cout << roar::cli::ToJson(*r) << "\n";
    } else {
      std::cout << "removed site " << rest[1];
      if (!r->slot_dropped() && !r->slot().empty()) {
        std::cout << " (its replication slot " << r->slot()
                  << " could not be dropped on the peer; drop it there: SELECT "
                     "pg_drop_replication_slot('"
                  << r->slot() << "'))";
      }
      std::cout << "\n";
    }
    return roar::cli::kExitOk;
  }
  if (verb != "list" || rest.size() > 1) {
    return Usage(absl::InvalidArgumentError(absl::StrCat("usage: roar sites ", usage)));
  }
  auto r = client.ListSites();
  if (!r.ok()) return Fail(r.status());
  if (g.json) {
    std::cout << roar::cli::ToJson(*r) << "\n";
    return roar::cli::kExitOk;
  }
  std::cout << "site " << r->site() << ": " << r->sites_size() << " peer"
            << (r->sites_size() == 1 ? "" : "s") << "\n";
  Table t({"peer", "state", "lag bytes", "last message s", "errors", "error"});
  for (const auto& s : r->sites()) {
    t.Add({s.name(), s.state(), s.lag_bytes() < 0 ? "?" : std::to_string(s.lag_bytes()),
           s.seconds_since_last_message() < 0 ? "-" : Fixed(s.seconds_since_last_message(), 1),
           std::to_string(s.apply_errors() + s.sync_errors()), s.last_error()});
  }
  if (!t.empty()) std::cout << t.Render();
  for (const auto& s : r->sites()) {
    if (s.resume_command().empty()) continue;
    std::cout << s.name() << " is " << s.state()
              << "; once the cause is fixed: " << s.resume_command() << "  (SQL: " << s.resume_sql()
              << ")\n";
  }
  for (const auto& w : r->warnings()) std::cout << "warning: " << w << "\n";
  return roar::cli::kExitOk;
}

// "reader", "writer", "admin" (the enum's name without its prefix).
std::string TokenRoleName(v1::TokenRole role) {
  std::string name = v1::TokenRole_Name(role);
  name = name.substr(std::min(name.size(), std::string("TOKEN_ROLE_").size()));
  for (auto& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return name;
}

std::string UnixTime(int64_t seconds) {
  if (seconds <= 0) return "-";
  std::time_t t = static_cast<std::time_t>(seconds);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", std::gmtime(&t));
  return buf;
}

int CmdToken(Global& g, Args args) {
  std::vector<std::string> rest;
  std::string role;
  ArgParser p("roar token", "create --role reader|writer|admin NAME | revoke NAME | list",
              "Bearer tokens of this site (needs an admin token: --token-file or $ROAR_TOKEN).\n"
              "`create` prints the new token's secret once; keep it in a file and pass it with\n"
              "--token-file. `revoke` stops a token within a second on every server of the\n"
              "site. `list` shows every token without secrets.");
  AddGlobal(p, g);
  p.Rest("ARGS", &rest, "create NAME, revoke NAME or list")
      .Option("role", &role, "ROLE", "create: reader, writer or admin");
  if (int rc = ParseOrExit(p, args); rc >= 0) return rc;
  auto client = MakeClient(g);
  const std::string verb = rest.empty() ? "list" : rest[0];
  if (verb == "create") {
    v1::CreateTokenRequest req;
    v1::TokenRole parsed = v1::TOKEN_ROLE_UNSPECIFIED;
    std::string upper = "TOKEN_ROLE_" + role;
    for (auto& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    if (role != "unspecified" && v1::TokenRole_Parse(upper, &parsed)) {
      req.set_role(parsed);
    } else {
      return Usage(absl::InvalidArgumentError(
          absl::StrCat("--role: expected reader, writer or admin, got '", role, "'")));
    }
    if (rest.size() != 2) {
      return Usage(absl::InvalidArgumentError("usage: roar token create --role ROLE NAME"));
    }
    req.set_name(rest[1]);
    auto r = client.CreateToken(req);
    if (!r.ok()) return Fail(r.status());
    if (g.json) {
      std::cout << roar::cli::ToJson(*r) << "\n";
    } else {
      std::cout << r->secret() << "\n";
      std::cerr << "roar: token '" << r->token().name() << "' (" << role
                << ") created; its secret above is shown only now\n";
    }
    return roar::cli::kExitOk;
  }
  if (verb == "revoke") {
    if (rest.size() != 2) return Usage(absl::InvalidArgumentError("usage: roar token revoke NAME"));
    v1::RevokeTokenRequest req;
    req.set_name(rest[1]);
    auto r = client.RevokeToken(req);
    if (!r.ok()) return Fail(r.status());
    if (g.json) {
      std::cout << roar::cli::ToJson(*r) << "\n";
    } else {
      std::cout << "revoked token " << rest[1] << "\n";
    }
    return roar::cli::kExitOk;
  }
  if (verb != "list" || rest.size() > 1) {
    return Usage(absl::InvalidArgumentError(
        "usage: roar token create --role ROLE NAME | revoke NAME | list"));
  }
  auto r = client.ListTokens();
  if (!r.ok()) return Fail(r.status());
  if (g.json) {
    std::cout << roar::cli::ToJson(*r) << "\n";
    return roar::cli::kExitOk;
  }
  Table t({"id", "name", "role", "created (UTC)", "revoked (UTC)"});
  for (const auto& k : r->tokens()) {
    t.Add({std::to_string(k.id()), k.name(), TokenRoleName(k.role()), UnixTime(k.created_at()),
           UnixTime(k.revoked_at())});
  }
  if (!t.empty()) std::cout << t.Render();
  return roar::cli::kExitOk;
}

// ---------------------------------------------------------------- learn

// A protobuf timestamp as "YYYY-MM-DD HH:MM:SS" (UTC), "-" when unset.
std::string TimeText(const google::protobuf::Timestamp& ts) {
  if (ts.seconds() == 0 && ts.nanos() == 0) return "-";
  time_t t = static_cast<time_t>(ts.seconds());
  tm parts{};
  gmtime_r(&t, &parts);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", &parts);
  return buf;
}

const char* JobStateName(v1::JobState s) {
  switch (s) {
    case v1::JOB_STATE_QUEUED:
      return "queued";
    case v1::JOB_STATE_RUNNING:
      return "running";
    case v1::JOB_STATE_SUCCEEDED:
      return "succeeded";
    case v1::JOB_STATE_FAILED:
      return "failed";
    case v1::JOB_STATE_CANCELLED:
      return "cancelled";
    case v1::JOB_STATE_SKIPPED:
      return "skipped";
    default:
      return "?";
  }
}

bool Finished(v1::JobState s) {
  return s == v1::JOB_STATE_SUCCEEDED || s == v1::JOB_STATE_FAILED ||
         s == v1::JOB_STATE_CANCELLED || s == v1::JOB_STATE_SKIPPED;
}

// "k=v, ..." sorted by key.
template <typename Map>
std::string Pairs(const Map& map, int decimals = -1) {
  std::map<std::string, std::string> sorted;
  for (const auto& [k, v] : map) {
    if constexpr (std::is_arithmetic_v<std::decay_t<decltype(v)>>) {
      sorted[k] = decimals < 0 ? absl::StrCat(v) : Fixed(v, decimals);
    } else {
      sorted[k] = v;
    }
  }
  std::vector<std::string> parts;
  for (const auto& [k, v] : sorted) parts.push_back(absl::StrCat(k, "=", v));
  return parts.empty() ? "-" : absl::StrJoin(parts, ", ");
}

// A model's held-out figures next to the base rate's: "AUC 0.91 (base 0.74),
// log-loss 0.052 (base 0.081), Brier 0.013 (base 0.016), ECE 0.004 (base 0.006)".
std::string HeldOutText(const v1::Model& m) {
  const auto& metrics = m.metrics();
  auto get = [&](const char* name) -> std::optional<double> {
    auto it = metrics.find(name);
    if (it == metrics.end()) return std::nullopt;
    return it->second;
  };
  std::vector<std::string> parts;
  for (auto [label, name, base] : {std::tuple{"AUC", "held_out_auc", "base_auc"},
                                   std::tuple{"log-loss", "log_loss", "base_log_loss"},
                                   std::tuple{"Brier", "brier", "base_brier"},
                                   std::tuple{"ECE", "ece", "base_ece"}}) {
    auto v = get(name);
    if (!v) continue;
    auto b = get(base);
    parts.push_back(absl::StrCat(label, " ", Fixed(*v, 4), b ? absl::StrCat(" (base ", Fixed(*b, 4), ")") : ""));
  }
  if (auto n = get("held_out_positives")) {
    parts.push_back(absl::StrCat("on ", Fixed(*n, 0), " holding + ",
                                 Fixed(get("held_out_known_negatives").value_or(0), 0), " negative + ",
                                 Fixed(get("held_out_unobserved").value_or(0), 0), " unobserved cells"));
  }
  return parts.empty() ? Pairs(metrics, 4) : absl::StrJoin(parts, ", ");
}

// The reliability bins of a model as a plot series.
roar::common::ReliabilitySeries SeriesOf(
    const std::string& label,
    const google::protobuf::RepeatedPtrField<v1::ReliabilityBin>& bins, double ece) {
  roar::common::ReliabilitySeries s;
  s.label = label;
  s.ece = ece;
  for (const auto& b : bins) {
    s.bins.push_back(roar::common::ReliabilityBin{b.lower(), b.upper(), b.mean_predicted(),
                                                  b.observed_rate(), b.weight(), b.count()});
  }
  return s;
}

void PrintJob(const v1::Job& j) {
  std::cout << "job " << j.id() << ": " << j.learner() << " (" << j.trigger() << "), "
            << JobStateName(j.state()) << ", " << static_cast<int>(j.progress() * 100 + 0.5)
            << "%\n";
  if (!j.parameters().empty()) std::cout << "  parameters: " << Pairs(j.parameters()) << "\n";
  std::cout << "  created " << TimeText(j.created_at()) << ", started "
            << TimeText(j.started_at()) << ", finished " << TimeText(j.finished_at()) << "\n";
  if (j.model_version() != 0) std::cout << "  model " << j.model_version() << "\n";
  if (!j.error().empty()) std::cout << "  error: " << j.error() << "\n";
  for (const auto& line : j.log()) std::cout << "  | " << line << "\n";
}

int CmdLearn(Global& g, Args args) {
  std::vector<std::string> rest, params;
  std::string learner;
  bool wait = false;
  int limit = 0;
  ArgParser p("roar learn",
              "train [--learner ha|mmr] [--param K=V,...] [--wait] | jobs [JOB] | cancel JOB |\n"
              "       models | reliability VERSION [--plot FILE.png] | activate VERSION | rollback",
              "Background learning. `train` starts a training job (its id is printed; --wait\n"
              "follows it to the end); `jobs` lists jobs with state and progress (one JOB: its\n"
              "log); `models` lists the models, the active one marked, with parameters,\n"
              "training size and held-out calibration (AUC, log-loss, Brier score, ECE, each\n"
              "next to the per-column base rate's); `reliability` shows a model's reliability\n"
              "diagram (--plot draws it as a PNG); `activate` makes a model active; `rollback`\n"
              "re-activates the model active before the current one. A job with too little\n"
              "evidence to judge a model ends `skipped`, with the reason.");
  AddGlobal(p, g);
  std::string plot;
  p.Rest("ARGS", &rest,
         "train, jobs [JOB], cancel JOB, models, reliability VERSION, activate VERSION or "
         "rollback")
      .Option("learner", &learner, "NAME", "train: ha or mmr (default: the server's first)")
      .Option("param", &params, "K=V,...", "train: learner parameters")
      .Flag("wait", &wait,
            "train: wait for the job to end; exit 1 if it failed or was cancelled (a skipped "
            "job, too little evidence, exits 0)")
      .Option("plot", &plot, "FILE.png", "reliability: draw the diagram into FILE.png")
      .Option("limit", &limit, "N", "jobs, models: at most N (0: the server's default)");
  if (int rc = ParseOrExit(p, args); rc >= 0) return rc;
  if (limit < 0) return Usage(absl::InvalidArgumentError("--limit must be >= 0"));
  auto client = MakeClient(g);
  const std::string verb = rest.empty() ? "" : rest[0];
  auto usage = [&](const char* text) { return Usage(absl::InvalidArgumentError(text)); };
  if (verb == "train") {
    if (rest.size() != 1) return usage("usage: roar learn train [--learner NAME] [--wait]");
    v1::StartTrainingRequest req;
    req.set_learner(learner);
    for (const auto& kv : params) {
      auto eq = kv.find('=');
      if (eq == std::string::npos || eq == 0) {
        return Usage(
            absl::InvalidArgumentError(absl::StrCat("--param '", kv, "' is not KEY=VALUE")));
      }
      (*req.mutable_parameters())[kv.substr(0, eq)] = kv.substr(eq + 1);
    }
    auto started = client.StartTraining(req);
    if (!started.ok()) return Fail(started.status());
    if (!wait) {
      if (g.json) {
        std::cout << roar::cli::ToJson(*started) << "\n";
      } else {
        std::cout << "job " << started->job_id() << " queued\n";
      }
      return roar::cli::kExitOk;
    }
    // Follows the job: its new log lines on stderr, the outcome on stdout.
    int shown = 0;
    absl::StatusOr<v1::Job> job;
    while (true) {
      job = client.GetJob(started->job_id());
      if (!job.ok()) return Fail(job.status());
      for (; shown < job->log_size(); ++shown) {
        std::cerr << "job " << job->id() << ": " << job->log(shown) << "\n";
      }
      if (Finished(job->state())) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    if (g.json) {
      std::cout << roar::cli::ToJson(*job) << "\n";
    } else {
      std::cout << "job " << job->id() << " " << JobStateName(job->state());
      if (job->model_version() != 0) std::cout << ": model " << job->model_version();
      if (!job->error().empty()) std::cout << ": " << job->error();
      std::cout << "\n";
    }
    return job->state() == v1::JOB_STATE_SUCCEEDED || job->state() == v1::JOB_STATE_SKIPPED
               ? roar::cli::kExitOk
               : roar::cli::kExitFailure;
  }
  if (verb == "jobs" && rest.size() == 2) {
    auto job = client.GetJob(rest[1]);
    if (!job.ok()) return Fail(job.status());
    if (g.json) {
      std::cout << roar::cli::ToJson(*job) << "\n";
    } else {
      PrintJob(*job);
    }
    return roar::cli::kExitOk;
  }
  if (verb == "jobs" && rest.size() == 1) {
    auto jobs = client.ListJobs(static_cast<uint32_t>(limit));
    if (!jobs.ok()) return Fail(jobs.status());
    if (g.json) {
      std::cout << roar::cli::ToJson(*jobs) << "\n";
      return roar::cli::kExitOk;
    }
    Table t({"job", "learner", "trigger", "state", "progress", "model", "created", "last"});
    for (const auto& j : jobs->jobs()) {
      std::string last = !j.error().empty() ? j.error() : j.log().empty() ? "" : *j.log().rbegin();
      t.Add({j.id(), j.learner(), j.trigger(), JobStateName(j.state()),
             absl::StrCat(static_cast<int>(j.progress() * 100 + 0.5), "%"),
             j.model_version() == 0 ? "-" : std::to_string(j.model_version()),
             TimeText(j.created_at()), last});
    }
    std::cout << jobs->jobs_size() << " job" << (jobs->jobs_size() == 1 ? "" : "s") << "\n";
    if (!t.empty()) std::cout << t.Render();
    return roar::cli::kExitOk;
  }
  if (verb == "cancel") {
    if (rest.size() != 2) return usage("usage: roar learn cancel JOB");
    auto job = client.CancelJob(rest[1]);
    if (!job.ok()) return Fail(job.status());
    if (g.json) {
      std::cout << roar::cli::ToJson(*job) << "\n";
    } else {
      std::cout << "job " << job->id() << " " << JobStateName(job->state()) << "\n";
    }
    return roar::cli::kExitOk;
  }
  if (verb == "models") {
    if (rest.size() != 1) return usage("usage: roar learn models [--limit N]");
    auto models = client.ListModels(static_cast<uint32_t>(limit));
    if (!models.ok()) return Fail(models.status());
    if (g.json) {
      std::cout << roar::cli::ToJson(*models) << "\n";
      return roar::cli::kExitOk;
    }
    Table t({"version", "learner", "active", "status", "trained", "cells", "predictions",
             "held-out", "parameters", "reason"});
    for (const auto& m : models->models()) {
      t.Add({std::to_string(m.version()), m.learner(), m.active() ? "active" : "", m.status(),
             TimeText(m.trained_at()), std::to_string(m.training_size()),
             m.predictions_pruned() ? "pruned" : std::to_string(m.prediction_count()),
             HeldOutText(m), Pairs(m.parameters()), m.reason()});
    }
    std::cout << models->models_size() << " model" << (models->models_size() == 1 ? "" : "s")
              << "\n";
    if (!t.empty()) std::cout << t.Render();
    return roar::cli::kExitOk;
  }
  if (verb == "reliability") {
    int64_t version = 0;
    if (rest.size() != 2 || !absl::SimpleAtoi(rest[1], &version) || version <= 0) {
      return usage("usage: roar learn reliability VERSION [--plot FILE.png]");
    }
    auto models = client.ListModels(0);
    if (!models.ok()) return Fail(models.status());
    const v1::Model* model = nullptr;
    for (const auto& m : models->models()) {
      if (m.version() == version) model = &m;
    }
    if (model == nullptr) {
      return Fail(absl::NotFoundError(absl::StrCat("model ", version, " does not exist")));
    }
    if (model->reliability().empty()) {
      return Fail(absl::FailedPreconditionError(absl::StrCat(
          "model ", version, " has no reliability diagram (it was trained before calibration)")));
    }
    auto metric = [&](const char* name) {
      auto it = model->metrics().find(name);
      return it == model->metrics().end() ? 0.0 : it->second;
    };
    if (!plot.empty()) {
      roar::common::ReliabilityPlot diagram;
      diagram.title = absl::StrCat("model ", version, " (", model->learner(), "), held-out cells");
      diagram.series.push_back(SeriesOf(absl::StrCat("model ", version), model->reliability(),
                                        metric("ece")));
      diagram.series.push_back(
          SeriesOf("base rate", model->base_rate_reliability(), metric("base_ece")));
      if (absl::Status s = roar::common::WriteReliabilityPng(diagram, plot); !s.ok()) {
        return Fail(s);
      }
    }
    if (g.json) {
      std::cout << roar::cli::ToJson(*model) << "\n";
      return roar::cli::kExitOk;
    }
    std::cout << "model " << version << " (" << model->learner() << "): " << HeldOutText(*model)
              << "\n";
    Table t({"bin", "cells", "weight", "mean predicted", "observed"});
    for (const auto& b : model->reliability()) {
      t.Add({absl::StrCat("[", Fixed(b.lower(), 1), ", ", Fixed(b.upper(), 1), ")"),
             std::to_string(b.count()), Fixed(b.weight(), 1),
             b.weight() > 0 ? Fixed(b.mean_predicted(), 4) : "-",
             b.weight() > 0 ? Fixed(b.observed_rate(), 4) : "-"});
    }
    std::cout << t.Render();
    if (!plot.empty()) std::cout << "wrote " << plot << "\n";
    return roar::cli::kExitOk;
  }
  if (verb == "activate" || verb == "rollback") {
    absl::StatusOr<v1::Model> model;
    if (verb == "activate") {
      int64_t version = 0;
      if (rest.size() != 2 || !absl::SimpleAtoi(rest[1], &version) || version <= 0) {
        return usage("usage: roar learn activate VERSION (a model version > 0)");
      }
      model = client.ActivateModel(version);
    } else {
      if (rest.size() != 1) return usage("usage: roar learn rollback");
      model = client.RollbackModel();
    }
    if (!model.ok()) return Fail(model.status());
    if (g.json) {
      std::cout << roar::cli::ToJson(*model) << "\n";
    } else {
      std::cout << "model " << model->version() << " (" << model->learner() << ") is active\n";
    }
    return roar::cli::kExitOk;
  }
  return usage(
      "usage: roar learn train [--learner NAME] [--wait] | jobs [JOB] | cancel JOB | models | "
      "reliability VERSION [--plot FILE.png] | activate VERSION | rollback");
}

constexpr const char* kCommands =
    "commands:\n"
    "  health [SERVICE]                    whether the server serves (grpc.health.v1)\n"
    "  affordances OBJECT [--known-only]   every affordance of an object\n"
    "  objects [--with PRED,...]           objects holding predicates (or all objects)\n"
    "  substitutes OBJECT --scene A,B,...  scene objects that can replace OBJECT\n"
    "  score OBJECT ACTION ROLE            score, confidence, provenance of one cell\n"
    "  observe OBJECT ACTION ROLE SCORE    record one observation [--source S]\n"
    "  import FILE.csv                     import observations (object,action,preposition,\n"
    "                                      predicate,score)\n"
    "  features import FILE.csv | show OBJECT...   object feature vectors\n"
    "  predicates [define ACTION ROLE NAME]        list or define planning predicates\n"
    "  list objects|actions|roles          entity names\n"
    "  watch [--from REVISION]             stream changes\n"
    "  sites list|add|remove|resume NAME   peer sites (logical replication)\n"
    "  token create --role ROLE NAME | revoke NAME | list   bearer tokens\n"
    "  learn train|jobs|cancel|models|reliability|activate|rollback  learning and models\n"
    "\n"
    "Global options (--server, --json, --timeout-ms, --token-file, --tls-*) may also follow\n"
    "the command.\n"
    "`roar COMMAND --help` describes one command.\n"
    "Exit codes: 0 ok, 1 failure, 2 usage error or bad input, 3 not found,\n"
    "4 server unreachable or failed.";

}  // namespace

int main(int argc, char** argv) {
  Global g;
  std::vector<std::string> all(argv + 1, argv + argc);
  // The command is the first argument that is neither an option nor the
  // value of a global option.
  size_t cmd_index = all.size();
  for (size_t i = 0; i < all.size(); ++i) {
    const std::string& a = all[i];
    if (kGlobalValueOptions.count(a)) {
      ++i;
      continue;
    }
    if (!a.starts_with("-")) {
      cmd_index = i;
      break;
    }
  }
  const std::map<std::string, int (*)(Global&, Args)> commands = {
      {"health", CmdHealth},         {"affordances", CmdAffordances},
      {"objects", CmdObjects},       {"substitutes", CmdSubstitutes},
      {"score", CmdScore},           {"observe", CmdObserve},
      {"import", CmdImport},         {"features", CmdFeatures},
      {"predicates", CmdPredicates}, {"list", CmdList},
      {"watch", CmdWatch},           {"sites", CmdSites},
      {"token", CmdToken},
      {"learn", CmdLearn},
  };
  if (cmd_index == all.size()) {
    ArgParser p("roar", "[--server ADDR] [--json] COMMAND [ARGS...]",
                "Command-line client of the ROAR knowledge server.");
    AddGlobal(p, g);
    p.Epilog(kCommands);
    auto parsed = p.Parse(all);
    if (!parsed.ok()) return Usage(parsed.status());
    std::cout << p.Help();
    return parsed->help ? roar::cli::kExitOk : roar::cli::kExitUsage;
  }
  auto it = commands.find(all[cmd_index]);
  if (it == commands.end()) {
    std::cerr << "roar: unknown command '" << all[cmd_index] << "'\n\n" << kCommands << "\n";
    return roar::cli::kExitUsage;
  }
  std::vector<std::string> rest;
  for (size_t i = 0; i < all.size(); ++i) {
    if (i != cmd_index) rest.push_back(all[i]);
  }
  return it->second(g, rest);
}
