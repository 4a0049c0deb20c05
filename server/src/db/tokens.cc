// Bearer tokens in the database: their administration, and the live ones
// kept current by LISTEN.
#include "db/tokens.h"

#include <pqxx/pqxx>

#include "absl/strings/str_cat.h"
#include "db/pg_status.h"
#include "roar/common/log.h"
#include "roar/common/status.h"

namespace roar::server {
namespace {

v1::TokenRole RoleFromName(const std::string& name) {
  std::string upper = "TOKEN_ROLE_" + name;
  for (auto& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  v1::TokenRole role = v1::TOKEN_ROLE_UNSPECIFIED;
  return name != "unspecified" && v1::TokenRole_Parse(upper, &role) ? role
                                                                     : v1::TOKEN_ROLE_UNSPECIFIED;
}

// The name rule of roar.tokens (CHECK tokens_name_valid), checked before the
// database so that the error says what a name may be (and so that a NUL byte,
// which libpq would cut the name at, never reaches it).
absl::Status CheckTokenName(const std::string& name) {
  if (name.empty() || name.size() > 100 ||
      name.find_first_not_of(
          "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_.@-") !=
          std::string::npos) {
    std::string shown = name.substr(0, 120);
    for (char& c : shown) {
      if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) c = '?';
    }
    return absl::InvalidArgumentError(
        absl::StrCat("name: expected 1-100 letters, digits and _.@-, got '", shown, "'"));
  }
  return absl::OkStatus();
}

// The status of a failed token administration call (call inside `catch`):
// the code by SQLSTATE (pg_status.h: a refused value is INVALID_ARGUMENT, a
// name taken ALREADY_EXISTS, a lost connection UNAVAILABLE) and a message
// that says what to do. `what` is e.g. "creating token", `name` the token's.
absl::Status TokenError(const std::string& what, const std::string& name) {
  const std::string context = name.empty() ? what : absl::StrCat(what, " '", name, "'");
  try {
    throw;
  } catch (const pqxx::sql_error& e) {
    const std::string state = SqlStateOf(e);
    const absl::StatusCode code = CodeForSqlState(state);
    if (code == absl::StatusCode::kAlreadyExists) {
      return absl::AlreadyExistsError(absl::StrCat(
          "a live token named '", name, "' exists; revoke it first or choose another name"));
    }
    if (code == absl::StatusCode::kInvalidArgument) {
      return absl::InvalidArgumentError(absl::StrCat(
          context, ": the database refused it: ", PrimaryMessage(e), " [SQLSTATE ", state, "]"));
    }
    return StatusFromCurrentException(context);
  } catch (...) {
    return StatusFromCurrentException(context);
  }
}

}  // namespace

std::string TokenRoleName(v1::TokenRole role) {
  if (role == v1::TOKEN_ROLE_UNSPECIFIED || !v1::TokenRole_IsValid(role)) return "none";
  std::string name = v1::TokenRole_Name(role).substr(std::string("TOKEN_ROLE_").size());
  for (auto& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return name;
}

absl::StatusOr<v1::CreateTokenResponse> TokenAdmin::Create(const v1::CreateTokenRequest& request) {
  std::string role = TokenRoleName(request.role());
  if (!v1::TokenRole_IsValid(request.role()) || request.role() == v1::TOKEN_ROLE_UNSPECIFIED) {
    return absl::InvalidArgumentError("role: expected reader, writer or admin");
  }
  const std::string& name = request.name();
  ROAR_RETURN_IF_ERROR(CheckTokenName(name));
  try {
    pqxx::connection c(conninfo_);
    pqxx::work tx(c);
    std::string secret = tx.exec_params1("SELECT roar.create_token($1, $2)", role, name)[0].as<std::string>();
    auto row = tx.exec_params1(
        "SELECT id, extract(epoch FROM created_at)::bigint FROM roar.tokens "
        "WHERE name = $1 AND revoked_at IS NULL",
        name);
    tx.commit();
    v1::CreateTokenResponse out;
    out.set_secret(secret);
    auto* t = out.mutable_token();
    t->set_id(row[0].as<int64_t>());
    t->set_name(name);
    t->set_role(request.role());
    t->set_created_at(row[1].as<int64_t>());
    log::Info("token_created").Kv("name", name).Kv("role", role);
    return out;
  } catch (...) {
    return TokenError("creating token", name);
  }
}

absl::StatusOr<v1::RevokeTokenResponse> TokenAdmin::Revoke(const v1::RevokeTokenRequest& request) {
  ROAR_RETURN_IF_ERROR(CheckTokenName(request.name()));
  try {
    pqxx::connection c(conninfo_);
    pqxx::work tx(c);
    bool revoked =
        tx.exec_params1("SELECT roar.revoke_token($1)", request.name())[0].as<bool>();
    tx.commit();
    if (!revoked) {
      return absl::NotFoundError(absl::StrCat("no live token named '", request.name(), "'"));
    }
    log::Info("token_revoked").Kv("name", request.name());
    v1::RevokeTokenResponse out;
    out.set_revoked(true);
    return out;
  } catch (...) {
    return TokenError("revoking token", request.name());
  }
}

absl::StatusOr<v1::ListTokensResponse> TokenAdmin::List() {
  try {
    pqxx::connection c(conninfo_);
    pqxx::read_transaction tx(c);
    v1::ListTokensResponse out;
    for (const auto& row : tx.exec(
             "SELECT id, name, role, extract(epoch FROM created_at)::bigint, "
             "coalesce(extract(epoch FROM revoked_at)::bigint, 0) FROM roar.tokens ORDER BY id")) {
      auto* t = out.add_tokens();
      t->set_id(row[0].as<int64_t>());
      t->set_name(row[1].as<std::string>());
      t->set_role(RoleFromName(row[2].as<std::string>()));
      t->set_created_at(row[3].as<int64_t>());
      t->set_revoked_at(row[4].as<int64_t>());
    }
    return out;
  } catch (...) {
    return TokenError("listing tokens", "");
  }
}

absl::StatusOr<absl::flat_hash_map<std::string, TokenInfo>> TokenAdmin::Live() {
  try {
    pqxx::connection c(conninfo_);
    pqxx::read_transaction tx(c);
    absl::flat_hash_map<std::string, TokenInfo> out;
    for (const auto& row :
         tx.exec("SELECT hash, name, role FROM roar.tokens WHERE revoked_at IS NULL")) {
      pqxx::binarystring hash(row[0]);
      out[hash.str()] = TokenInfo{row[1].as<std::string>(), RoleFromName(row[2].as<std::string>())};
    }
    return out;
  } catch (...) {
    return TokenError("loading tokens", "");
  }
}

TokenRefresher::TokenRefresher(std::string conninfo, TokenAdmin* admin, OnTokens on_tokens)
    : conninfo_(std::move(conninfo)), admin_(admin), on_tokens_(std::move(on_tokens)) {}

TokenRefresher::~TokenRefresher() { Stop(); }

absl::Status TokenRefresher::LoadNow() {
  auto live = admin_->Live();
  if (!live.ok()) return live.status();
  on_tokens_(std::move(*live));
  return absl::OkStatus();
}

void TokenRefresher::Start() { thread_ = std::thread([this] { Run(); }); }

void TokenRefresher::Poke() {
  std::lock_guard<std::mutex> lock(mu_);
  poked_ = true;
}

void TokenRefresher::Stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  if (thread_.joinable()) thread_.join();
}

namespace {

struct TokensReceiver : pqxx::notification_receiver {
  TokensReceiver(pqxx::connection_base& c, bool* flag)
      : pqxx::notification_receiver(c, "roar_tokens"), flag_(flag) {}
  void operator()(const std::string&, int) override { *flag_ = true; }
  bool* flag_;
};

}  // namespace

void TokenRefresher::Run() {
  auto backoff = std::chrono::milliseconds(100);
  bool failing = false;
  auto stopping = [this] {
    std::lock_guard<std::mutex> lock(mu_);
    return stop_;
  };
  while (!stopping()) {
    try {
      pqxx::connection conn(conninfo_);
      bool changed = false;
      TokensReceiver receiver(conn, &changed);
      conn.get_notifs();  // LISTEN is in place: what changes from now on is announced
      // Whatever changed while not listening.
      if (absl::Status s = LoadNow(); !s.ok()) throw std::runtime_error(std::string(s.message()));
      if (failing) log::Info("token_listener_recovered");
      failing = false;
      backoff = std::chrono::milliseconds(100);
      while (!stopping()) {
        // Wakes at least every 200 ms to notice Stop.
        conn.await_notification(0, 200000);
        bool poked = false;
        {
          std::lock_guard<std::mutex> lock(mu_);
          std::swap(poked, poked_);
        }
        if (changed || poked) {
          changed = false;
          if (absl::Status s = LoadNow(); !s.ok()) {
            throw std::runtime_error(std::string(s.message()));
          }
        }
        if (!conn.is_open()) throw std::runtime_error("connection closed");
      }
    } catch (const std::exception& e) {
      if (!failing) log::Warning("token_listener_failed").Kv("error", e.what());
      failing = true;
      std::this_thread::sleep_for(backoff);
      backoff = std::min(backoff * 2, std::chrono::milliseconds(5000));
    }
  }
}

}  // namespace roar::server
