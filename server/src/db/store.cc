// The store: libpqxx queries for writes, administration and the read model.
#include "db/store.h"

#include <algorithm>
#include <atomic>

#include <charconv>
#include <cmath>
#include <condition_variable>
#include <functional>
#include <map>
#include <mutex>
#include <pqxx/pqxx>
#include <set>
#include <string_view>
#include <thread>
#include <tuple>

#include "absl/strings/str_cat.h"
#include "db/pg_status.h"
#include "roar/common/status.h"
#include "read/source_proto.h"
#include "read/validation.h"

namespace roar::server {
namespace {

using Clock = std::chrono::system_clock;

// PostgreSQL array literal of strings: {"a","b\"c"}.
std::string TextArray(const std::vector<std::string>& items) {
  std::string out = "{";
  for (size_t i = 0; i < items.size(); ++i) {
    if (i) out += ',';
    out += '"';
    for (char c : items[i]) {
      if (c == '"' || c == '\\') out += '\\';
      out += c;
    }
    out += '"';
  }
  return out + "}";
}

// PostgreSQL array literal of numbers, exact (shortest round-trip form).
template <typename T>
std::string NumberArray(const std::vector<T>& items) {
  std::string out = "{";
  char buf[64];
  for (size_t i = 0; i < items.size(); ++i) {
    if (i) out += ',';
    auto [end, ec] = std::to_chars(buf, buf + sizeof buf, items[i]);
    out.append(buf, end);
  }
  return out + "}";
}

// Parses a PostgreSQL bigint[] literal {1,2,3}.
std::vector<int64_t> ParseIdArray(const std::string& text) {
  std::vector<int64_t> ids;
  const char* p = text.c_str();
  const char* end = p + text.size();
  while (p < end) {
    if (*p == '-' || (*p >= '0' && *p <= '9')) {
      int64_t v = 0;
      auto r = std::from_chars(p, end, v);
      ids.push_back(v);
      p = r.ptr;
    } else {
      ++p;
    }
  }
  return ids;
}

// A double column's value. libpqxx 6.4 parses floating point through a
// locale-bound std::istream, about a microsecond a value: the read model's
// loads parse four per row, so they use std::from_chars (exact, and it reads
// PostgreSQL's NaN, Infinity and -Infinity). Falls back to libpqxx for
// anything from_chars does not take whole.
double DoubleOf(const pqxx::field& f) {
  const char* text = f.c_str();
  const char* end = text + f.size();
  double v = 0;
  auto [ptr, ec] = std::from_chars(text, end, v);
  if (ec == std::errc() && ptr == end) return v;
  return f.as<double>();
}

int64_t MicrosFromEpochText(const pqxx::field& f) {
  // Loaded as extract(epoch ...) * 1e6 to avoid parsing timestamps.
  return f.is_null() ? 0 : static_cast<int64_t>(DoubleOf(f));
}

void SetTimestamp(double epoch_seconds, google::protobuf::Timestamp* ts) {
  double whole = std::floor(epoch_seconds);
  ts->set_seconds(static_cast<int64_t>(whole));
  ts->set_nanos(static_cast<int32_t>((epoch_seconds - whole) * 1e9));
}

// Sets the statement timeout of the current transaction to what is left of
// the deadline; DEADLINE_EXCEEDED if nothing is left.
absl::Status ApplyDeadline(pqxx::transaction_base& tx, Clock::time_point deadline) {
  auto left =
      std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
  if (left <= 0)
    return absl::DeadlineExceededError("deadline exceeded before the database was asked");
  tx.exec("SET LOCAL statement_timeout = " + std::to_string(std::min<int64_t>(left, 600000)));
  return absl::OkStatus();
}

// One row per current statement, and one per cell for all its execution
// outcomes (roar.current_evidence, sql/migrations/008_execution_evidence.sql).
// `from` is the view, or the function of 012 that reads some cells of it.
std::string LoadCurrentFrom(const std::string& from) {
  return absl::StrCat(
      "SELECT object, action, role, source, score, weight,"
      " extract(epoch FROM observed_at) * 1000000, mean_square, observations FROM ",
      from);
}

// A model's predictions as the read model loads them, and one row of them.
constexpr const char* kLoadPredictions =
    "SELECT object, action, role, score, confidence FROM roar.predictions";

CellPrediction PredictionOf(const pqxx::row& r) {
  return CellPrediction{r[0].as<std::string>(), r[1].as<std::string>(), r[2].as<std::string>(),
                        DoubleOf(r[3]), DoubleOf(r[4])};
}

// Groups rows of LoadCurrentFrom, ordered by object, into one LoadedObject per
// object, handed on as soon as the object's last row has been read.
class CurrentRowGrouper {
 public:
  explicit CurrentRowGrouper(std::function<void(LoadedObject&&)> emit) : emit_(std::move(emit)) {}

  void Add(const pqxx::row& r) {
    const std::string_view object(r[0].c_str(), r[0].size());
    if (object != object_) {
      Finish();
      object_.assign(object);
    }
    Row row;
    if (!ParseSource(r[3].as<std::string>(), &row.evidence.source)) return;
    row.action = r[1].as<std::string>();
    row.role = r[2].as<std::string>();
    row.evidence.score = DoubleOf(r[4]);
    row.evidence.weight = DoubleOf(r[5]);
    row.evidence.observed_at_us = MicrosFromEpochText(r[6]);
    row.evidence.mean_square = DoubleOf(r[7]);
    row.evidence.count = r[8].as<uint32_t>();
    rows_.push_back(std::move(row));
  }

  // Hands on the object being read: its rows grouped by cell (a cell's
  // statements and its executions need not be adjacent), in cell order.
  void Finish() {
    if (object_.empty()) return;
    LoadedObject o;
    o.name = std::move(object_);
    object_.clear();
    std::stable_sort(rows_.begin(), rows_.end(), [](const Row& a, const Row& b) {
      return std::tie(a.action, a.role) < std::tie(b.action, b.role);
    });
    for (size_t i = 0; i < rows_.size();) {
      size_t j = i;
      cell_.clear();
      while (j < rows_.size() && rows_[j].action == rows_[i].action &&
             rows_[j].role == rows_[i].role) {
        cell_.push_back(rows_[j].evidence);
        ++j;
      }
      o.facts.push_back(
          CellFact{std::move(rows_[i].action), std::move(rows_[i].role), BeliefOfCurrent(cell_)});
      i = j;
    }
    rows_.clear();
    emit_(std::move(o));
  }

 private:
  struct Row {
    std::string action, role;
    Evidence evidence;
  };
  std::function<void(LoadedObject&&)> emit_;
  std::string object_;
  std::vector<Row> rows_;       // of object_
  std::vector<Evidence> cell_;  // scratch: one cell's rows
};

// Groups rows of LoadCurrentFrom (ordered by object) into objects with facts.
void AddCurrentRows(const pqxx::result& rows, std::map<std::string, LoadedObject>* objects) {
  CurrentRowGrouper grouper([&](LoadedObject&& o) {
    LoadedObject& held = (*objects)[o.name];
    held.name = o.name;
    for (auto& f : o.facts) held.facts.push_back(std::move(f));
  });
  for (const auto& r : rows) grouper.Add(r);
  grouper.Finish();
}

// Rows a full load fetches at a time: a chunk's result is what the load holds
// of the database at once, whatever its size.
constexpr int kLoadChunkRows = 10000;

// Runs `query` in `tx` through a cursor, calling `row` for each row, fetched
// kLoadChunkRows at a time.
template <typename RowFn>
void ForEachRowInChunks(pqxx::transaction_base& tx, const std::string& query, RowFn&& row) {
  tx.exec("DECLARE roar_load NO SCROLL CURSOR FOR " + query);
  const std::string fetch = "FETCH " + std::to_string(kLoadChunkRows) + " FROM roar_load";
  for (;;) {
    pqxx::result chunk = tx.exec(fetch);
    for (const auto& r : chunk) row(r);
    if (chunk.size() < static_cast<pqxx::result::size_type>(kLoadChunkRows)) break;
  }
  tx.exec("CLOSE roar_load");
}

// Every predicate definition, as (action, role, name).
PredicateRows ReadPredicates(pqxx::transaction_base& tx) {
  PredicateRows rows;
  for (const auto& r : tx.exec("SELECT action, role, name FROM roar.predicates")) {
    rows.emplace_back(r[0].as<std::string>(), r[1].as<std::string>(), r[2].as<std::string>());
  }
  return rows;
}

// Streams the active model of `tx`'s snapshot: its version (0: none), then
// its predictions one object at a time.
void StreamModel(pqxx::transaction_base& tx, const std::function<void(int64_t)>& model,
                 const std::function<void(std::vector<CellPrediction>&&)>& predictions) {
  pqxx::result active = tx.exec("SELECT version FROM roar.models WHERE active");
  const int64_t version = active.empty() ? 0 : active[0][0].as<int64_t>();
  model(version);
  if (version == 0) return;
  std::vector<CellPrediction> of_object;
  ForEachRowInChunks(
      tx,
      absl::StrCat(kLoadPredictions, " WHERE model_version = ", version, " ORDER BY object"),
      [&](const pqxx::row& r) {
        CellPrediction p = PredictionOf(r);
        if (!of_object.empty() && of_object.front().object != p.object) {
          predictions(std::move(of_object));
          of_object.clear();
        }
        of_object.push_back(std::move(p));
      });
  if (!of_object.empty()) predictions(std::move(of_object));
}

}  // namespace

// Takes on `role` for the session when the login user may (is a member of
// it, as the embedded cluster's superuser is), so that a connection can do no
// more than its duty needs; returns whether it did. Without the role (an
// administrator who did not create it) the connection keeps the login user's
// rights.
bool AssumeRole(pqxx::connection& c, const std::string& role) {
  pqxx::nontransaction tx(c);
  pqxx::result r = tx.exec_params(
      "SELECT pg_has_role(session_user, oid, 'MEMBER') FROM pg_roles WHERE rolname = $1", role);
  if (r.empty() || !r[0][0].as<bool>()) return false;
  tx.exec("SET ROLE " + tx.quote_name(role));
  return true;
}

// ---------------------------------------------------------------- FeedConnection

struct FeedConnection::Impl {
  std::unique_ptr<pqxx::connection> conn;
  std::vector<std::string> received;

  struct Receiver : pqxx::notification_receiver {
    Receiver(pqxx::connection_base& c, std::vector<std::string>* out)
        : pqxx::notification_receiver(c, kChangeChannel), out_(out) {}
    void operator()(const std::string& payload, int) override { out_->push_back(payload); }
    std::vector<std::string>* out_;
  };
  std::unique_ptr<Receiver> receiver;
};

FeedConnection::FeedConnection(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

FeedConnection::~FeedConnection() {
  // The receiver must go before the connection it is registered with.
  impl_->receiver.reset();
  impl_->conn.reset();
}

absl::StatusOr<std::unique_ptr<FeedConnection>> FeedConnection::Open(const std::string& conninfo) {
  auto impl = std::make_unique<Impl>();
  try {
    impl->conn = std::make_unique<pqxx::connection>(conninfo);
    AssumeRole(*impl->conn, "roar_reader");  // the read model only reads
    impl->receiver = std::make_unique<Impl::Receiver>(*impl->conn, &impl->received);
    // Registering the receiver LISTENs; make sure that happened now.
    impl->conn->get_notifs();
  } catch (...) {
    absl::Status s = StatusFromCurrentException("connecting the read model to PostgreSQL");
    if (s.code() != absl::StatusCode::kUnavailable) return absl::UnavailableError(s.message());
    return s;
  }
  return std::unique_ptr<FeedConnection>(new FeedConnection(std::move(impl)));
}

int FeedConnection::socket() const { return impl_->conn->sock(); }
int FeedConnection::backend_pid() const { return impl_->conn->backendpid(); }

absl::StatusOr<std::vector<std::string>> FeedConnection::TakeNotifications() {
  try {
    impl_->conn->get_notifs();
    if (!impl_->conn->is_open()) return absl::UnavailableError("read-model connection closed");
  } catch (...) {
    absl::Status s = StatusFromCurrentException("waiting for change notifications");
    return absl::UnavailableError(s.message());
  }
  std::vector<std::string> out;
  out.swap(impl_->received);
  return out;
}

absl::Status FeedConnection::LoadAll(const LoadSink& sink) {
  try {
    // One snapshot of the database for the whole load.
    pqxx::transaction<pqxx::repeatable_read, pqxx::read_only> tx(*impl_->conn);
    sink.predicates(ReadPredicates(tx));
    ForEachRowInChunks(tx, "SELECT name FROM roar.objects",
                       [&](const pqxx::row& r) { sink.object(r[0].as<std::string>()); });
    CurrentRowGrouper grouper(sink.facts);
    ForEachRowInChunks(tx, LoadCurrentFrom("roar.current_evidence ORDER BY object"),
                       [&](const pqxx::row& r) { grouper.Add(r); });
    grouper.Finish();
    StreamModel(tx, sink.model, sink.predictions);
    tx.commit();
  } catch (...) {
    return StatusFromCurrentException("loading the read model");
  }
  return absl::OkStatus();
}

absl::StatusOr<FullLoad> FeedConnection::LoadAll() {
  FullLoad load;
  std::map<std::string, LoadedObject> objects;
  LoadSink sink{
      .predicates = [&](PredicateRows&& rows) { load.predicates = std::move(rows); },
      .object = [&](std::string&& name) { objects[name].name = name; },
      .facts =
          [&](LoadedObject&& o) {
            LoadedObject& held = objects[o.name];
            held.name = o.name;
            held.facts = std::move(o.facts);
          },
      .model = [&](int64_t version) { load.model_version = version; },
      .predictions =
          [&](std::vector<CellPrediction>&& of_object) {
            for (auto& p : of_object) load.predictions.push_back(std::move(p));
          },
  };
  ROAR_RETURN_IF_ERROR(LoadAll(sink));
  for (auto& [name, o] : objects) load.objects.push_back(std::move(o));
  return load;
}

absl::StatusOr<ChangedLoad> FeedConnection::LoadChanged(const std::vector<std::string>& names) {
  ChangedLoad out;
  try {
    pqxx::read_transaction tx(*impl_->conn);
    std::string arr = TextArray(names);
    std::map<std::string, LoadedObject> objects;
    for (const auto& r :
         tx.exec_params("SELECT name FROM roar.objects WHERE name = ANY($1::text[])", arr)) {
      std::string name = r[0].as<std::string>();
      objects[name].name = name;
    }
    AddCurrentRows(
        tx.exec_params(
            LoadCurrentFrom("roar.current_evidence WHERE object = ANY($1::text[]) ORDER BY object"),
            arr),
        &objects);
    pqxx::result active = tx.exec("SELECT version FROM roar.models WHERE active");
    if (!active.empty()) {
      out.model_version = active[0][0].as<int64_t>();
      for (const auto& r :
           tx.exec_params(absl::StrCat(kLoadPredictions,
                                       " WHERE model_version = $1 AND object = ANY($2::text[])"),
                          out.model_version, arr)) {
        out.predictions.push_back(PredictionOf(r));
      }
    }
    tx.commit();
    for (auto& [name, o] : objects) out.objects.push_back(std::move(o));
  } catch (...) {
    return StatusFromCurrentException("loading changed objects");
  }
  return out;
}

absl::StatusOr<std::vector<LoadedObject>> FeedConnection::LoadCells(
    const std::vector<ObjectCell>& cells) {
  std::vector<LoadedObject> out;
  if (cells.empty()) return out;
  try {
    std::vector<std::string> objects, actions, roles;
    objects.reserve(cells.size());
    actions.reserve(cells.size());
    roles.reserve(cells.size());
    for (const auto& c : cells) {
      objects.push_back(c.object);
      actions.push_back(c.action);
      roles.push_back(c.role);
    }
    pqxx::read_transaction tx(*impl_->conn);
    CurrentRowGrouper grouper([&](LoadedObject&& o) { out.push_back(std::move(o)); });
    for (const auto& r : tx.exec_params(
             LoadCurrentFrom("roar.current_evidence_of_cells($1::text[], $2::text[], $3::text[])"
                             " ORDER BY object"),
             TextArray(objects), TextArray(actions), TextArray(roles))) {
      grouper.Add(r);
    }
    grouper.Finish();
    tx.commit();
  } catch (...) {
    return StatusFromCurrentException("loading changed cells");
  }
  return out;
}

absl::StatusOr<PredicateRows> FeedConnection::LoadPredicates() {
  PredicateRows rows;
  try {
    pqxx::read_transaction tx(*impl_->conn);
    rows = ReadPredicates(tx);
    tx.commit();
  } catch (...) {
    return StatusFromCurrentException("loading predicates");
  }
  return rows;
}

absl::Status FeedConnection::LoadModel(
    const std::function<void(int64_t)>& model,
    const std::function<void(std::vector<CellPrediction>&&)>& predictions) {
  try {
    pqxx::transaction<pqxx::repeatable_read, pqxx::read_only> tx(*impl_->conn);
    StreamModel(tx, model, predictions);
    tx.commit();
  } catch (...) {
    return StatusFromCurrentException("loading the active model");
  }
  return absl::OkStatus();
}

// ---------------------------------------------------------------- Store

struct Store::Impl {
  std::string conninfo;
  StoreOptions options;
  // The role each connection takes on (AssumeRole).
  std::string role = "roar_writer";
  std::mutex mu;
  std::condition_variable cv;
  std::vector<std::unique_ptr<pqxx::connection>> idle;
  size_t open = 0;  // connections in use or idle

  // A connection borrowed from the pool; returned on destruction unless it broke.
  class Lease {
   public:
    Lease(Impl* pool, std::unique_ptr<pqxx::connection> c) : pool_(pool), conn_(std::move(c)) {}
    ~Lease() { pool_->Return(std::move(conn_), broken_); }
    pqxx::connection& operator*() { return *conn_; }
    void MarkBroken() { broken_ = true; }

   private:
    Impl* pool_;
    std::unique_ptr<pqxx::connection> conn_;
    bool broken_ = false;
  };

  absl::StatusOr<std::unique_ptr<Lease>> Acquire(Clock::time_point deadline) {
    std::unique_lock lock(mu);
    while (idle.empty() && open >= options.connections) {
      if (cv.wait_until(lock, deadline) == std::cv_status::timeout) {
        return absl::DeadlineExceededError("deadline exceeded waiting for a database connection");
      }
    }
    if (!idle.empty()) {
      auto c = std::move(idle.back());
      idle.pop_back();
      return std::make_unique<Lease>(this, std::move(c));
    }
    ++open;
    lock.unlock();
    try {
      auto c = std::make_unique<pqxx::connection>(conninfo);
      // Writes of evidence (or administration, for the administration pool).
      AssumeRole(*c, role);
      return std::make_unique<Lease>(this, std::move(c));
    } catch (...) {
      Return(nullptr, true);
      absl::Status s = StatusFromCurrentException("connecting to PostgreSQL");
      return absl::UnavailableError(s.message());
    }
  }

  void Return(std::unique_ptr<pqxx::connection> c, bool broken) {
    std::lock_guard lock(mu);
    if (broken || c == nullptr || !c->is_open()) {
      --open;
    } else {
      idle.push_back(std::move(c));
    }
    cv.notify_one();
  }

  // Runs `body(tx)` in one transaction on a pooled connection; maps errors.
  template <typename Body>
  absl::Status Transact(const char* what, Clock::time_point deadline, Body&& body) {
    ROAR_ASSIGN_OR_RETURN(auto lease, Acquire(deadline));
    try {
      pqxx::work tx(**lease);
      ROAR_RETURN_IF_ERROR(ApplyDeadline(tx, deadline));
      ROAR_RETURN_IF_ERROR(body(tx));
      tx.commit();
      return absl::OkStatus();
    } catch (const pqxx::broken_connection&) {
      lease->MarkBroken();
      return StatusFromCurrentException(what);
    } catch (const pqxx::in_doubt_error&) {
      lease->MarkBroken();
      return StatusFromCurrentException(what);
    } catch (...) {
      absl::Status s = StatusFromCurrentException(what);
      if (s.code() == absl::StatusCode::kUnavailable) lease->MarkBroken();
      // A statement timeout is the deadline the client gave.
      if (s.code() == absl::StatusCode::kDeadlineExceeded) {
        return absl::DeadlineExceededError(absl::StrCat(what, ": deadline exceeded"));
      }
      return s;
    }
  }
};

Store::Store(std::string conninfo, StoreOptions options)
    : impl_(std::make_unique<Impl>()), admin_(std::make_unique<Impl>()) {
  admin_->conninfo = options.admin_conninfo.empty() ? conninfo : options.admin_conninfo;
  admin_->options = options;
  admin_->options.connections = 1;
  admin_->role = "roar_admin";
  impl_->conninfo = std::move(conninfo);
  impl_->options = options;
}

Store::~Store() = default;

std::vector<int> Store::backend_pids() {
  std::lock_guard lock(impl_->mu);
  std::vector<int> pids;
  for (const auto& c : impl_->idle) pids.push_back(c->backendpid());
  return pids;
}

namespace {

absl::Status CheckObservation(const v1::Observation& o, const std::string& f) {
  ROAR_RETURN_IF_ERROR(CheckName([&] { return f + ".object"; }, o.object()));
  ROAR_RETURN_IF_ERROR(CheckName([&] { return f + ".action"; }, o.action()));
  ROAR_RETURN_IF_ERROR(CheckName([&] { return f + ".role"; }, o.role()));
  ROAR_RETURN_IF_ERROR(CheckUnit(f + ".score", o.score()));
  if (o.has_weight() && (!std::isfinite(o.weight()) || o.weight() <= 0)) {
    return absl::InvalidArgumentError(
        absl::StrCat(f, ".weight: ", o.weight(), " is not a finite number > 0"));
  }
  Source s;
  if (!FromProto(o.source(), &s)) {
    return absl::InvalidArgumentError(
        absl::StrCat(f, ".source: required (manual, domain, text, execution or import)"));
  }
  if (!o.author().empty()) ROAR_RETURN_IF_ERROR(CheckName([&] { return f + ".author"; }, o.author()));
  if (!o.predicate().empty()) ROAR_RETURN_IF_ERROR(CheckName([&] { return f + ".predicate"; }, o.predicate()));
  return absl::OkStatus();
}

// Defines the given (action, role) -> name predicates where none exists and
// checks that existing definitions agree.
absl::Status DefinePredicates(
    pqxx::transaction_base& tx,
    const std::map<std::pair<std::string, std::string>, std::string>& want) {
  if (want.empty()) return absl::OkStatus();
  std::vector<std::string> actions, roles, names;
  for (const auto& [key, name] : want) {
    actions.push_back(key.first);
    roles.push_back(key.second);
    names.push_back(name);
  }
  tx.exec_params(
      "INSERT INTO roar.predicates (action, role, name) "
      "SELECT * FROM unnest($1::text[], $2::text[], $3::text[]) ON CONFLICT DO NOTHING",
      TextArray(actions), TextArray(roles), TextArray(names));
  pqxx::result existing = tx.exec_params(
      "SELECT action, role, name FROM roar.predicates "
      "WHERE (action, role) IN (SELECT * FROM unnest($1::text[], $2::text[])) "
      "   OR name = ANY($3::text[])",
      TextArray(actions), TextArray(roles), TextArray(names));
  for (const auto& r : existing) {
    std::pair<std::string, std::string> key{r[0].as<std::string>(), r[1].as<std::string>()};
    std::string name = r[2].as<std::string>();
    auto it = want.find(key);
    if (it != want.end() && it->second != name) {
      return absl::InvalidArgumentError(absl::StrCat("predicate of (", key.first, ", ", key.second,
                                                     ") is '", name, "', not '", it->second,
                                                     "' (rename it with DefinePredicate)"));
    }
    for (const auto& [wkey, wname] : want) {
      if (wname == name && wkey != key) {
        return absl::InvalidArgumentError(absl::StrCat("predicate '", name, "' already names (",
                                                       key.first, ", ", key.second, ")"));
      }
    }
  }
  return absl::OkStatus();
}

void EnsureEntities(pqxx::transaction_base& tx, const char* table,
                    const std::set<std::string>& names) {
  if (names.empty()) return;
  tx.exec_params(absl::StrCat("INSERT INTO roar.", table,
                              " (name) SELECT unnest($1::text[]) ON CONFLICT DO NOTHING"),
                 TextArray(std::vector<std::string>(names.begin(), names.end())));
}

// The stored answer of a request id, if there is one.
absl::StatusOr<bool> Replay(pqxx::transaction_base& tx, const std::string& request_id,
                            v1::ObserveResponse* resp) {
  pqxx::result r = tx.exec_params(
      "SELECT site, observation_ids::text, extract(epoch FROM committed_at) "
      "FROM roar.requests WHERE request_id = $1",
      request_id);
  if (r.empty()) return false;
  std::string site = r[0][0].as<std::string>();
  for (int64_t id : ParseIdArray(r[0][1].as<std::string>())) {
    auto* k = resp->add_keys();
    k->set_site(site);
    k->set_id(id);
  }
  SetTimestamp(r[0][2].as<double>(), resp->mutable_committed_at());
  resp->set_replayed(true);
  return true;
}

}  // namespace

absl::StatusOr<v1::ObserveResponse> Store::Observe(const v1::ObserveRequest& req,
                                                   Clock::time_point deadline) {
  if (req.request_id().empty() || req.request_id().size() > 200) {
    return absl::InvalidArgumentError("request_id: required, 1-200 characters");
  }
  if (req.observations().empty()) {
    return absl::InvalidArgumentError("observations: the batch is empty");
  }
  ROAR_RETURN_IF_ERROR(
      CheckBatch("observations", req.observations().size(), impl_->options.max_batch));
  std::map<std::pair<std::string, std::string>, std::string> predicates;
  std::set<std::string> objects, actions, roles;
  const size_t n = req.observations().size();
  std::vector<std::string> col_object(n), col_action(n), col_role(n), col_source(n), col_author(n);
  std::vector<double> col_score(n), col_weight(n);
  for (size_t i = 0; i < n; ++i) {
    const v1::Observation& o = req.observations(static_cast<int>(i));
    std::string f = absl::StrCat("observations[", i, "]");
    ROAR_RETURN_IF_ERROR(CheckObservation(o, f));
    if (!o.predicate().empty()) {
      auto [it, inserted] = predicates.try_emplace({o.action(), o.role()}, o.predicate());
      if (!inserted && it->second != o.predicate()) {
        return absl::InvalidArgumentError(
            absl::StrCat(f, ".predicate: '", o.predicate(), "' contradicts '", it->second,
                         "' given earlier for the same (action, role)"));
      }
    }
    objects.insert(o.object());
    actions.insert(o.action());
    roles.insert(o.role());
    Source s;
    FromProto(o.source(), &s);
    col_object[i] = o.object();
    col_action[i] = o.action();
    col_role[i] = o.role();
    col_source[i] = SourceName(s);
    col_author[i] = o.author().empty() ? "anonymous" : o.author();
    col_score[i] = o.score();
    col_weight[i] = o.has_weight() ? o.weight() : 1.0;
  }

  v1::ObserveResponse resp;
  bool replayed = false;
  WriteFence* fence = impl_->options.fence;
  const uint64_t token = fence ? fence->Issue() : 0;
  // The mark rides in the write's own transaction (also a replay's: the first
  // answer committed before it), last: a transaction's notifications arrive
  // in the order they were raised, so the feed has the write's own ones when
  // it sees the mark.
  auto mark = [&](pqxx::work& tx) {
    if (fence) tx.exec_params("SELECT pg_notify($1, $2)", kChangeChannel, fence->Payload(token));
  };
  auto store = [&](pqxx::work& tx) -> absl::Status {
        resp.Clear();
        ROAR_ASSIGN_OR_RETURN(replayed, Replay(tx, req.request_id(), &resp));
        if (replayed) {
          mark(tx);
          return absl::OkStatus();
        }
        EnsureEntities(tx, "objects", objects);
        EnsureEntities(tx, "actions", actions);
        EnsureEntities(tx, "roles", roles);
        ROAR_RETURN_IF_ERROR(DefinePredicates(tx, predicates));
        std::vector<int64_t> ids;
        ids.reserve(n);
        for (const auto& r :
             tx.exec_params("SELECT nextval('roar.observation_id_seq') FROM generate_series(1, $1)",
                            static_cast<int64_t>(n))) {
          ids.push_back(r[0].as<int64_t>());
        }
        tx.exec_params(
            "INSERT INTO roar.observations "
            "(id, object, action, role, score, weight, source, author, request_id) "
            "SELECT u.id, u.object, u.action, u.role, u.score, u.weight, u.source, u.author, $9 "
            "FROM unnest($1::bigint[], $2::text[], $3::text[], $4::text[], $5::float8[], "
            "            $6::float8[], $7::text[], $8::text[]) "
            "     AS u(id, object, action, role, score, weight, source, author)",
            NumberArray(ids), TextArray(col_object), TextArray(col_action), TextArray(col_role),
            NumberArray(col_score), NumberArray(col_weight), TextArray(col_source),
            TextArray(col_author), req.request_id());
        pqxx::row r = tx.exec_params1(
            "INSERT INTO roar.requests (request_id, site, observation_ids) "
            "VALUES ($1, roar.local_site(), $2::bigint[]) "
            "RETURNING site, extract(epoch FROM committed_at)",
            req.request_id(), NumberArray(ids));
        std::string site = r[0].as<std::string>();
        for (int64_t id : ids) {
          auto* k = resp.add_keys();
          k->set_site(site);
          k->set_id(id);
        }
        SetTimestamp(r[1].as<double>(), resp.mutable_committed_at());
        mark(tx);
        return absl::OkStatus();
      };
  // The database unreachable (restarting after a crash, a connection lost):
  // try again until it answers, for at most `write_retry` and never past the
  // call's deadline. The request id makes a retry exactly-once, also where
  // the first attempt's commit outcome is unknown: a committed one replays.
  absl::Status status;
  const Clock::time_point retry_until =
      std::min(deadline, Clock::now() + impl_->options.write_retry);
  for (auto backoff = std::chrono::milliseconds(20);;
       backoff = std::min(backoff * 2, std::chrono::milliseconds(250))) {
    status = impl_->Transact("storing observations", deadline, store);
    // Also a deadlock or serialisation failure (ABORTED): writers upsert the
    // same cells' execution totals, and the request id keeps a retry
    // exactly-once.
    if ((status.code() != absl::StatusCode::kUnavailable &&
         status.code() != absl::StatusCode::kAborted) ||
        Clock::now() + backoff >= retry_until) {
      break;
    }
    write_retries_.fetch_add(1, std::memory_order_relaxed);
    std::this_thread::sleep_for(backoff);
  }
  if (status.code() == absl::StatusCode::kAlreadyExists) {
    // The same request id committed concurrently: answer with what it stored.
    resp.Clear();
    status = impl_->Transact("replaying a request", deadline, [&](pqxx::work& tx) -> absl::Status {
      ROAR_ASSIGN_OR_RETURN(replayed, Replay(tx, req.request_id(), &resp));
      if (!replayed) return absl::AbortedError("request id conflict; retry");
      mark(tx);
      return absl::OkStatus();
    });
  }
  if (!status.ok()) {
    if (fence) fence->Forget(token);
    return status;
  }
  if (fence) {
    // Answer once this server serves the write (read-your-writes), but no
    // later than the bound or the call's deadline: the write is committed
    // either way, and the feed catches up (after a reconnection, by a reload).
    fence->Committed(token);
    auto now = std::chrono::steady_clock::now();
    auto until = now + impl_->options.served_wait;
    auto left = std::chrono::duration_cast<std::chrono::steady_clock::duration>(deadline - Clock::now());
    if (now + left < until) until = now + left;
    fence->Wait(token, until);  // a timeout is counted by the fence
  }
  return resp;
}

absl::StatusOr<v1::SetFeaturesResponse> Store::SetFeatures(const v1::SetFeaturesRequest& req,
                                                           Clock::time_point deadline) {
  ROAR_RETURN_IF_ERROR(CheckName("object", req.object()));
  ROAR_RETURN_IF_ERROR(CheckBatch("features", req.features().size(), impl_->options.max_batch));
  std::vector<std::string> names;
  std::vector<double> values;
  for (const auto& [name, value] : req.features()) {
    ROAR_RETURN_IF_ERROR(CheckName(absl::StrCat("features[", name, "]"), name));
    if (!std::isfinite(value)) {
      return absl::InvalidArgumentError(
          absl::StrCat("features[", name, "]: ", value, " is not a finite number"));
    }
    names.push_back(name);
    values.push_back(value);
  }
  v1::SetFeaturesResponse resp;
  ROAR_RETURN_IF_ERROR(impl_->Transact("setting features", deadline, [&](pqxx::work& tx) {
    EnsureEntities(tx, "objects", {req.object()});
    if (req.replace()) {
      tx.exec_params(
          "DELETE FROM roar.object_features WHERE object = $1 AND NOT (feature = ANY($2::text[]))",
          req.object(), TextArray(names));
    }
    if (!names.empty()) {
      tx.exec_params(
          "INSERT INTO roar.object_features (object, feature, value) "
          "SELECT $1, f, v FROM unnest($2::text[], $3::float8[]) AS u(f, v) "
          "ON CONFLICT (object, feature) DO UPDATE SET value = EXCLUDED.value, updated_at = now() "
          "WHERE roar.object_features.value IS DISTINCT FROM EXCLUDED.value",
          req.object(), TextArray(names), NumberArray(values));
    }
    for (const auto& r : tx.exec_params(
             "SELECT feature, value FROM roar.object_features WHERE object = $1", req.object())) {
      (*resp.mutable_features())[r[0].as<std::string>()] = r[1].as<double>();
    }
    return absl::OkStatus();
  }));
  return resp;
}

absl::StatusOr<v1::GetFeaturesResponse> Store::GetFeatures(const v1::GetFeaturesRequest& req,
                                                           Clock::time_point deadline) {
  ROAR_RETURN_IF_ERROR(CheckBatch("objects", req.objects().size(), impl_->options.max_batch));
  std::vector<std::string> names;
  for (int i = 0; i < req.objects().size(); ++i) {
    ROAR_RETURN_IF_ERROR(CheckLookupName(absl::StrCat("objects[", i, "]"), req.objects(i)));
    names.push_back(req.objects(i));
  }
  v1::GetFeaturesResponse resp;
  ROAR_RETURN_IF_ERROR(impl_->Transact("reading features", deadline, [&](pqxx::work& tx) {
    std::set<std::string> known;
    for (const auto& r : tx.exec_params(
             "SELECT name FROM roar.objects WHERE name = ANY($1::text[])", TextArray(names))) {
      known.insert(r[0].as<std::string>());
    }
    std::map<std::string, std::map<std::string, double>> features;
    for (const auto& r : tx.exec_params("SELECT object, feature, value FROM roar.object_features "
                                        "WHERE object = ANY($1::text[])",
                                        TextArray(names))) {
      features[r[0].as<std::string>()][r[1].as<std::string>()] = r[2].as<double>();
    }
    std::set<std::string> done;
    for (const auto& name : names) {
      if (!done.insert(name).second) continue;
      if (!known.count(name)) {
        resp.add_unknown_objects(name);
        continue;
      }
      auto* o = resp.add_objects();
      o->set_object(name);
      for (const auto& [f, v] : features[name]) (*o->mutable_features())[f] = v;
    }
    return absl::OkStatus();
  }));
  return resp;
}

absl::StatusOr<v1::DefinePredicateResponse> Store::DefinePredicate(
    const v1::DefinePredicateRequest& req, Clock::time_point deadline) {
  const v1::Predicate& p = req.predicate();
  ROAR_RETURN_IF_ERROR(CheckName("predicate.name", p.name()));
  ROAR_RETURN_IF_ERROR(CheckName("predicate.action", p.action()));
  ROAR_RETURN_IF_ERROR(CheckName("predicate.role", p.role()));
  v1::DefinePredicateResponse resp;
  // Redefining is administration: on the administration connection.
  ROAR_RETURN_IF_ERROR(
      admin_->Transact("defining a predicate", deadline, [&](pqxx::work& tx) -> absl::Status {
        EnsureEntities(tx, "actions", {p.action()});
        EnsureEntities(tx, "roles", {p.role()});
        pqxx::result other = tx.exec_params(
            "SELECT action, role FROM roar.predicates WHERE name = $1 AND (action, role) <> ($2, "
            "$3)",
            p.name(), p.action(), p.role());
        if (!other.empty()) {
          return absl::AlreadyExistsError(absl::StrCat("predicate '", p.name(), "' already names (",
                                                       other[0][0].as<std::string>(), ", ",
                                                       other[0][1].as<std::string>(), ")"));
        }
        pqxx::row r = tx.exec_params1(
            "INSERT INTO roar.predicates (action, role, name) VALUES ($1, $2, $3) "
            "ON CONFLICT (action, role) DO UPDATE SET name = EXCLUDED.name, defined_at = now() "
            "RETURNING (xmax = 0)",
            p.action(), p.role(), p.name());
        resp.set_created(r[0].as<bool>());
        *resp.mutable_predicate() = p;
        return absl::OkStatus();
      }));
  return resp;
}

namespace {

absl::StatusOr<int64_t> PageSize(uint32_t requested) {
  if (requested == 0) return 1000;
  if (requested > 10000) {
    return absl::InvalidArgumentError(absl::StrCat("page_size: ", requested, " exceeds 10000"));
  }
  return requested;
}

}  // namespace

absl::StatusOr<v1::ListPredicatesResponse> Store::ListPredicates(
    const v1::ListPredicatesRequest& req, Clock::time_point deadline) {
  ROAR_ASSIGN_OR_RETURN(int64_t page, PageSize(req.page_size()));
  v1::ListPredicatesResponse resp;
  ROAR_RETURN_IF_ERROR(impl_->Transact("listing predicates", deadline, [&](pqxx::work& tx) {
    pqxx::result rows = tx.exec_params(
        "SELECT name, action, role FROM roar.predicates WHERE name > $1 ORDER BY name LIMIT $2",
        req.page_token(), page + 1);
    for (int64_t i = 0; i < static_cast<int64_t>(rows.size()) && i < page; ++i) {
      auto* p = resp.add_predicates();
      p->set_name(rows[i][0].as<std::string>());
      p->set_action(rows[i][1].as<std::string>());
      p->set_role(rows[i][2].as<std::string>());
    }
    if (static_cast<int64_t>(rows.size()) > page) {
      resp.set_next_page_token(resp.predicates(resp.predicates_size() - 1).name());
    }
    return absl::OkStatus();
  }));
  return resp;
}

absl::StatusOr<v1::ListEntitiesResponse> Store::ListEntities(const v1::ListEntitiesRequest& req,
                                                             Clock::time_point deadline) {
  const char* table = nullptr;
  switch (req.kind()) {
    case v1::ENTITY_KIND_OBJECT:
      table = "objects";
      break;
    case v1::ENTITY_KIND_ACTION:
      table = "actions";
      break;
    case v1::ENTITY_KIND_ROLE:
      table = "roles";
      break;
    default:
      return absl::InvalidArgumentError("kind: required (object, action or role)");
  }
  ROAR_ASSIGN_OR_RETURN(int64_t page, PageSize(req.page_size()));
  v1::ListEntitiesResponse resp;
  ROAR_RETURN_IF_ERROR(impl_->Transact("listing entities", deadline, [&](pqxx::work& tx) {
    // Keyset paging: the token is the last name of the previous page.
    pqxx::result rows = tx.exec_params(
        absl::StrCat("SELECT name FROM roar.", table,
                     " WHERE name > $1 AND starts_with(name, $2) ORDER BY name LIMIT $3"),
        req.page_token(), req.prefix(), page + 1);
    for (int64_t i = 0; i < static_cast<int64_t>(rows.size()) && i < page; ++i) {
      resp.add_names(rows[i][0].as<std::string>());
    }
    if (static_cast<int64_t>(rows.size()) > page)
      resp.set_next_page_token(resp.names(resp.names_size() - 1));
    return absl::OkStatus();
  }));
  return resp;
}

}  // namespace roar::server
