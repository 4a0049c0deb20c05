// `roar token create|revoke|list`: the site's bearer tokens.
#include <algorithm>
#include <cctype>
#include <ctime>
#include <iostream>

#include "absl/strings/str_cat.h"
#include "cli_util.h"
#include "command_util.h"
#include "roar/common/command.h"

namespace roar::cli {
namespace {

namespace v1 = roar::v1;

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

int RunToken(Args args) {
  Global g;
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
  if (auto rc = p.ParseOrExit(args, kProgram)) return *rc;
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

const CommandRegistrar kToken("token", "bearer tokens", &RunToken,
                              "create --role ROLE NAME | revoke NAME | list");

}  // namespace
}  // namespace roar::cli
