// The change feed: LISTEN/NOTIFY -> incremental snapshot updates.
#include "db/change_feed.h"

#include <malloc.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <boost/asio/bind_executor.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/posix/stream_descriptor.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <charconv>
#include <iterator>
#include <map>
#include <optional>
#include <set>
#include <tuple>
#include <unordered_map>
#include <unordered_set>

#include "db/store.h"
#include "read/affordance_queries.h"
#include "roar/common/log.h"
#include "roar/common/status.h"

namespace roar::server {
namespace asio = boost::asio;

struct ChangeFeed::Impl : std::enable_shared_from_this<ChangeFeed::Impl> {
  Impl(asio::io_context& io, std::string info, SnapshotHolder* h, ChangeLog* l, ChangeFeedOptions o)
      : strand(asio::make_strand(io)),
        timer(strand),
        conninfo(std::move(info)),
        holder(h),
        log(l),
        options(o) {}

  asio::strand<asio::io_context::executor_type> strand;
  asio::steady_timer timer;
  std::unique_ptr<asio::posix::stream_descriptor> descriptor;
  std::unique_ptr<FeedConnection> conn;
  std::string conninfo;
  SnapshotHolder* holder;
  ChangeLog* log;
  ChangeFeedOptions options;
  std::atomic<bool> up{false};
  std::atomic<int> pid{0};
  bool stopped = false;
  bool flush_armed = false;
  std::chrono::steady_clock::time_point last_trim = std::chrono::steady_clock::now();
  std::chrono::milliseconds backoff{10};
  uint64_t revision = 0;

  // What notifications asked for, not yet loaded.
  std::set<std::string> objects;      // facts:/object: payloads
  // cell: payloads, per object: (action, role) of cells with new evidence
  std::map<std::string, std::set<std::pair<std::string, std::string>>> cells;
  std::set<std::string> predictions;  // predictions: payloads
  std::set<std::string> features;     // features: payloads
  bool predicates = false;
  bool model = false;
  bool reload = false;                // reload payloads: everything
  std::vector<uint64_t> marks;        // this server's writes, covered by the next swap

  bool Pending() const {
    return !objects.empty() || !cells.empty() || !predictions.empty() || !features.empty() ||
           predicates || model || reload || !marks.empty();
  }
  void ClearPending() {
    objects.clear();
    cells.clear();
    predictions.clear();
    features.clear();
    predicates = model = reload = false;
    marks.clear();
  }

  // The next change, without a body (FactsChange adds one).
  PendingChange MakeChange(v1::ChangeKind kind, const std::string& object, int64_t model_version) {
    auto c = std::make_shared<v1::AffordanceChange>();
    c->set_revision(++revision);
    c->set_server_instance(log->instance());
    c->set_kind(kind);
    c->set_object(object);
    c->set_model_version(model_version);
    return {std::move(c), nullptr};
  }

  // An object's facts changed: the change names it, and its affordances are
  // filled in from its entry in `snap` when a watcher first reads it.
  PendingChange FactsChange(const Snapshot& snap, const std::string& name) {
    PendingChange change = MakeChange(v1::CHANGE_KIND_FACTS, name, 0);
    change.body = [entry = snap.FindShared(name), columns = snap.columns](v1::AffordanceChange* c) {
      KnownAffordances(*columns, *entry, c->mutable_affordances());
    };
    return change;
  }

  static bool SameFacts(const ObjectEntry* before, const ObjectEntry* now) {
    bool same = before != nullptr && before->facts.size() == now->facts.size();
    for (size_t i = 0; same && i < now->facts.size(); ++i) {
      const auto& a = before->facts[i];
      const auto& c = now->facts[i];
      same = a.column == c.column && a.belief.score == c.belief.score &&
             a.belief.confidence == c.belief.confidence &&
             a.belief.observation_count == c.belief.observation_count;
    }
    return same;
  }

  // Whether `entry` holds exactly `facts` (as loaded, any order).
  static bool SameLoadedFacts(const ColumnTable& columns, const ObjectEntry& entry,
                              const std::vector<CellFact>& facts) {
    if (entry.facts.size() != facts.size()) return false;
    std::vector<std::pair<ColumnId, const Belief*>> loaded;
    loaded.reserve(facts.size());
    for (const auto& f : facts) {
      const int64_t c = columns.Find(f.action, f.role);
      if (c < 0) return false;
      loaded.emplace_back(static_cast<ColumnId>(c), &f.belief);
    }
    std::sort(loaded.begin(), loaded.end());
    for (size_t i = 0; i < loaded.size(); ++i) {
      if (entry.facts[i].column != loaded[i].first || !(entry.facts[i].belief == *loaded[i].second)) {
        return false;
      }
    }
    return true;
  }

  // Whether `entry` holds exactly the active model's `predictions` of it.
  static bool SameLoadedPredictions(const ColumnTable& columns, const ObjectEntry& entry,
                                    const std::vector<CellPrediction>& predictions) {
    if (entry.inferred.size() != predictions.size()) return false;
    std::vector<std::tuple<ColumnId, double, double>> loaded;
    loaded.reserve(predictions.size());
    for (const auto& p : predictions) {
      const int64_t c = columns.Find(p.action, p.role);
      if (c < 0) return false;
      loaded.emplace_back(static_cast<ColumnId>(c), p.score, p.confidence);
    }
    std::vector<std::tuple<ColumnId, double, double>> held;
    held.reserve(entry.inferred.size());
    for (const auto& i : entry.inferred) held.emplace_back(i.column, i.score, i.confidence);
    std::sort(loaded.begin(), loaded.end());
    std::sort(held.begin(), held.end());
    return loaded == held;
  }

  // Loads everything and makes the snapshot hold exactly that (what is no
  // longer in the database is gone); objects whose facts differ, and those
  // gone, are announced. The new snapshot is built on the current one: an
  // object whose facts and predictions did not change keeps its entry (and
  // its reply cache), so that a reload after a reconnection costs the load
  // and what changed, not a second whole snapshot beside the first. Reads
  // keep the current snapshot meanwhile.
  absl::Status Reload(bool announce) {
    auto started = std::chrono::steady_clock::now();
    // This server's writes committed so far are in the load.
    std::vector<uint64_t> covered = options.fence ? options.fence->CommittedSoFar()
                                                  : std::vector<uint64_t>{};
    covered.insert(covered.end(), marks.begin(), marks.end());
    auto base = holder->Get();
    SnapshotBuilder b(base);
    // Column ids stay those of the current snapshot (changes in the log were
    // computed with them); new ones are added after.
    const ColumnTable& columns = *base->columns;
    std::unordered_set<std::string> present, with_facts, predicted;
    std::vector<std::string> names;   // objects whose facts changed
    std::vector<std::string> unheld;  // objects of roar.objects the snapshot does not hold
    size_t reloaded = 0;
    int64_t model_version = 0;
    // The load streams in: an object's rows are compared with what the
    // snapshot holds as soon as they are read and dropped when equal, so the
    // reload holds only what changed, never the whole database as rows.
    FeedConnection::LoadSink sink{
        .predicates = [&](PredicateRows&& rows) { b.SetPredicates(std::move(rows)); },
        .object =
            [&](std::string&& name) {
              if (base->Find(name) == nullptr) unheld.push_back(name);
              present.insert(std::move(name));
            },
        .facts =
            [&](LoadedObject&& o) {
              present.insert(o.name);
              with_facts.insert(o.name);
              const ObjectEntry* e = base->Find(o.name);
              if (e != nullptr && SameLoadedFacts(columns, *e, o.facts)) return;
              names.push_back(o.name);
              b.SetFacts(o.name, std::move(o.facts));
              ++reloaded;
            },
        .model =
            [&](int64_t version) {
              model_version = version;
              if (version != base->model_version) b.SetModel(version, {});
            },
        .predictions =
            [&](std::vector<CellPrediction>&& of_object) {
              const std::string name = of_object.front().object;
              present.insert(name);
              predicted.insert(name);
              if (model_version != base->model_version) {
                b.AddModelPredictions(name, std::move(of_object));
                return;
              }
              const ObjectEntry* e = base->Find(name);
              if (e != nullptr && SameLoadedPredictions(columns, *e, of_object)) return;
              b.SetPredictions(name, std::move(of_object));
              ++reloaded;
            },
    };
    ROAR_RETURN_IF_ERROR(conn->LoadAll(sink));
    // An object without evidence (features only, or nothing yet) is served
    // too, as an object with no facts.
    for (auto& name : unheld) {
      if (with_facts.count(name)) continue;
      b.SetFacts(name, {});
      names.push_back(std::move(name));
      ++reloaded;
    }
    const bool model_changed = model_version != base->model_version;
    if (!model_changed) {
      base->ForEachObject([&](const ObjectEntry& e) {
        if (!e.inferred.empty() && !predicted.count(e.name) && present.count(e.name)) {
          b.SetPredictions(e.name, {});
          ++reloaded;
        }
      });
    }
    std::vector<std::string> gone;
    base->ForEachObject([&](const ObjectEntry& e) {
      if (!present.count(e.name)) {
        gone.push_back(e.name);
      } else if (!with_facts.count(e.name) && !e.facts.empty()) {
        b.SetFacts(e.name, {});  // its evidence went; the model still predicts it
        names.push_back(e.name);
      }
    });
    for (const auto& name : gone) b.RemoveObject(name);
    // Where most of it changed (the first load, a model activated), building
    // every shard and posting afresh is cheaper than patching them.
    b.set_full_rebuild(options.full_rebuild || model_changed ||
                       4 * (reloaded + gone.size()) > base->size());
    auto snap = b.Build(0);  // its revision is set once the changes are counted
    std::vector<PendingChange> changes;
    if (announce) {
      for (const auto& name : names) {
        const ObjectEntry* now = snap->Find(name);
        if (now != nullptr && !SameFacts(base->Find(name), now)) {
          changes.push_back(FactsChange(*snap, name));
        }
      }
      std::sort(gone.begin(), gone.end());
      for (const auto& name : gone) changes.push_back(MakeChange(v1::CHANGE_KIND_REMOVED, name, 0));
      if (model_changed) changes.push_back(MakeChange(v1::CHANGE_KIND_MODEL, "", model_version));
      changes.push_back(MakeChange(v1::CHANGE_KIND_PREDICATES, "", 0));
    } else {
      ++revision;
    }
    snap->revision = revision;
    holder->Set(snap);
    if (options.fence) options.fence->Covered(covered);
    if (announce) {
      log->Append(std::move(changes));
    } else {
      log->SetBase(revision);
    }
    log::Info("read_model_loaded")
        .Kv("objects", snap->size())
        .Kv("changed", reloaded + gone.size())
        .Kv("columns", snap->columns->columns.size())
        .Kv("model_version", snap->model_version)
        .Kv("revision", revision)
        .Kv("ms", std::chrono::duration_cast<std::chrono::milliseconds>(
                      std::chrono::steady_clock::now() - started)
                      .count());
    return absl::OkStatus();
  }

  // Takes one payload; returns the new-evidence notifications it stands for.
  size_t Parse(const std::string& payload) {
    auto colon = payload.find(':');
    std::string kind = payload.substr(0, colon);
    std::string arg = colon == std::string::npos ? "" : payload.substr(colon + 1);
    if (kind == "facts" || kind == "object") {
      objects.insert(arg);
      return kind == "facts" ? 1 : 0;
    } else if (kind == "cell") {
      // object U+001F action U+001F role (migration 012); no name holds the
      // separator. Anything else names the object to reload whole.
      const size_t a = arg.find('\x1f');
      const size_t r = a == std::string::npos ? a : arg.find('\x1f', a + 1);
      if (r == std::string::npos) {
        objects.insert(arg.substr(0, a));
      } else {
        cells[arg.substr(0, a)].emplace(arg.substr(a + 1, r - a - 1), arg.substr(r + 1));
      }
      return 1;
    } else if (kind == "predictions") {
      predictions.insert(arg);
    } else if (kind == "features") {
      features.insert(arg);
    } else if (kind == "predicates") {
      predicates = true;
    } else if (kind == "models") {
      model = true;
    } else if (kind == "reload") {
      // "reload" (a TRUNCATE) or "reload:KIND:N" (one statement changed N
      // objects; N new-evidence notifications when KIND is facts).
      reload = true;
      if (arg.starts_with("facts:")) {
        size_t n = 0;
        std::from_chars(arg.data() + 6, arg.data() + arg.size(), n);
        return n;
      }
    } else if (kind == "mark") {
      if (options.fence) {
        if (auto token = options.fence->Parse(arg)) marks.push_back(*token);
      }
    }
    return 0;
  }

  // Loads what the pending notifications name and swaps in a new snapshot.
  absl::Status Apply() {
    if (reload) {
      ROAR_RETURN_IF_ERROR(Reload(true));
      ClearPending();
      return absl::OkStatus();
    }
    auto base = holder->Get();
    SnapshotBuilder b(base);
    b.set_full_rebuild(options.full_rebuild);
    std::set<std::string> named = objects;
    named.insert(predictions.begin(), predictions.end());
    // Cells with new evidence, of objects the snapshot holds and no payload
    // named whole: only those cells are read (an object new to the snapshot
    // is read whole).
    std::vector<ObjectCell> cell_list;
    std::vector<std::string> cell_objects;
    for (auto& [object, of_object] : cells) {
      if (named.count(object)) continue;
      if (base->Find(object) == nullptr) {
        named.insert(object);
        objects.insert(object);
        continue;
      }
      cell_objects.push_back(object);
      for (const auto& [action, role] : of_object) cell_list.push_back({object, action, role});
    }
    std::vector<std::string> names(named.begin(), named.end());
    ChangedLoad loaded;
    if (!names.empty()) {
      ROAR_ASSIGN_OR_RETURN(loaded, conn->LoadChanged(names));
    }
    std::map<std::string, LoadedObject> loaded_cells;
    if (!cell_list.empty()) {
      ROAR_ASSIGN_OR_RETURN(auto rows, conn->LoadCells(cell_list));
      for (auto& o : rows) loaded_cells.emplace(o.name, std::move(o));
    }
    std::optional<PredicateRows> preds;
    if (predicates) {
      ROAR_ASSIGN_OR_RETURN(preds, conn->LoadPredicates());
    }
    if (preds) b.SetPredicates(std::move(*preds));
    // Which named objects still exist: in roar.objects, or predicted by the
    // active model.
    std::set<std::string> predicted;
    // A model activated since (or a per-object change of another model
    // than the one served): the whole model, streamed into the builder one
    // object at a time.
    const bool model_changed =
        model || (!names.empty() && loaded.model_version != base->model_version);
    int64_t model_version = base->model_version;
    if (model_changed) {
      ROAR_RETURN_IF_ERROR(conn->LoadModel(
          [&](int64_t version) {
            model_version = version;
            b.SetModel(version, {});
          },
          [&](std::vector<CellPrediction>&& of_object) {
            const std::string name = of_object.front().object;
            if (named.count(name)) predicted.insert(name);
            b.AddModelPredictions(name, std::move(of_object));
          }));
    } else {
      std::map<std::string, std::vector<CellPrediction>> per_object;
      for (auto& p : loaded.predictions) per_object[p.object].push_back(std::move(p));
      for (const auto& name : names) {
        auto it = per_object.find(name);
        if (it != per_object.end()) predicted.insert(name);
        // Without a model change, the named objects' predictions are reloaded.
        if (it != per_object.end() || base->Find(name) != nullptr) {
          b.SetPredictions(name, it == per_object.end() ? std::vector<CellPrediction>{}
                                                        : std::move(it->second));
        }
      }
    }
    for (const auto& object : cell_objects) {
      auto it = loaded_cells.find(object);
      b.SetCells(object, cells.at(object),
                 it == loaded_cells.end() ? std::vector<CellFact>{} : std::move(it->second.facts));
    }
    std::set<std::string> existing;
    for (auto& o : loaded.objects) {
      existing.insert(o.name);
      b.SetFacts(o.name, std::move(o.facts));
    }
    std::vector<std::string> removed;
    for (const auto& name : names) {
      if (existing.count(name)) continue;
      if (predicted.count(name)) {
        if (objects.count(name)) b.SetFacts(name, {});  // its evidence went
        continue;
      }
      if (base->Find(name) != nullptr) removed.push_back(name);
      b.RemoveObject(name);
    }
    auto snap = b.Build(0);
    std::vector<PendingChange> changes;
    if (predicates) changes.push_back(MakeChange(v1::CHANGE_KIND_PREDICATES, "", 0));
    if (model_changed) changes.push_back(MakeChange(v1::CHANGE_KIND_MODEL, "", model_version));
    // In name order, the objects read whole and those of which some cells
    // were (both lists are sorted, and disjoint).
    std::vector<std::string> announced;
    announced.reserve(names.size() + cell_objects.size());
    std::merge(names.begin(), names.end(), cell_objects.begin(), cell_objects.end(),
               std::back_inserter(announced));
    for (const auto& name : announced) {
      const ObjectEntry* now = snap->Find(name);
      if (now == nullptr) continue;
      if (objects.count(name) || cells.count(name)) {
        changes.push_back(FactsChange(*snap, name));
      } else if (!model_changed) {
        // The active model's predictions of this object changed.
        changes.push_back(MakeChange(v1::CHANGE_KIND_MODEL, name, model_version));
      }
    }
    for (const auto& name : removed)
      changes.push_back(MakeChange(v1::CHANGE_KIND_REMOVED, name, 0));
    for (const auto& f : features) changes.push_back(MakeChange(v1::CHANGE_KIND_FEATURES, f, 0));
    snap->revision = revision;
    holder->Set(snap);
    log->Append(std::move(changes));
    if (options.fence) options.fence->Covered(marks);
    ClearPending();
    TrimNowAndThen();
    return absl::OkStatus();
  }

  // Every applied change frees the entries it replaced, and glibc keeps freed
  // pages in its free lists: the resident size then wanders by tens of MiB
  // with the heap's use unchanged. Giving them back every few seconds of
  // changes keeps it where the use is. It runs on the feed's strand and costs
  // 10-25 ms per 100 MiB of fragmented heap (100-170 ms per GiB, measured
  // with half of a heap of 96-byte blocks freed): at a million objects it
  // would hold up the changes behind it, and belongs on a thread of its own.
  void TrimNowAndThen() {
    const auto now = std::chrono::steady_clock::now();
    if (now - last_trim < std::chrono::seconds(5)) return;
    last_trim = now;
    ::malloc_trim(0);
  }

  void Wait() {
    if (stopped || !conn) return;
    auto self = shared_from_this();
    descriptor->async_wait(asio::posix::stream_descriptor::wait_read,
                           asio::bind_executor(strand, [self](boost::system::error_code ec) {
                             self->OnReadable(ec);
                           }));
  }

  void OnReadable(boost::system::error_code ec) {
    if (stopped || ec == asio::error::operation_aborted) return;
    if (ec) return Lost(absl::UnavailableError(ec.message()));
    if (!Collect()) return;
    Wait();
  }

  // Takes the notifications received so far (also those libpq buffered while
  // the feed's own queries ran, which leave the socket unreadable) and arms
  // the flush. False if the connection broke.
  bool Collect() {
    auto payloads = conn->TakeNotifications();
    if (!payloads.ok()) {
      Lost(payloads.status());
      return false;
    }
    size_t evidence = 0;
    for (const auto& p : *payloads) evidence += Parse(p);
    if (evidence > 0 && options.on_evidence) options.on_evidence(evidence);
    if (Pending() && !flush_armed) {
      flush_armed = true;
      // A writer of this server waits for its mark: no coalescing delay.
      timer.expires_after(marks.empty() ? options.coalesce : std::chrono::milliseconds(0));
      auto self = shared_from_this();
      timer.async_wait(asio::bind_executor(strand, [self](boost::system::error_code e) {
        self->flush_armed = false;
        if (e || self->stopped || !self->conn) return;
        if (absl::Status s = self->Apply(); !s.ok()) {
          self->Lost(s);
          return;
        }
        self->Collect();
      }));
    }
    return true;
  }

  // The connection broke: serve the last snapshot and reconnect with back-off.
  void Lost(const absl::Status& why) {
    if (!conn) return;
    log::Warning("read_model_disconnected").Kv("error", std::string(why.message()));
    up = false;
    pid = 0;
    if (descriptor) {
      boost::system::error_code ignored;
      descriptor->cancel(ignored);
      descriptor.reset();
    }
    conn.reset();
    timer.cancel();
    flush_armed = false;
    backoff = std::chrono::milliseconds(10);
    ScheduleReconnect();
  }

  void ScheduleReconnect() {
    if (stopped) return;
    timer.expires_after(backoff);
    auto self = shared_from_this();
    timer.async_wait(asio::bind_executor(strand, [self](boost::system::error_code e) {
      if (e || self->stopped) return;
      absl::Status s = self->Connect(true);
      if (!s.ok()) {
        self->conn.reset();
        self->descriptor.reset();
        self->backoff = std::min(self->backoff * 2, self->options.max_backoff);
        self->ScheduleReconnect();
        return;
      }
      log::Info("read_model_reconnected").Kv("backend_pid", self->pid.load());
      if (self->Collect()) self->Wait();
    }));
  }

  absl::Status Connect(bool announce) {
    auto c = FeedConnection::Open(conninfo);
    if (!c.ok()) return c.status();
    conn = std::move(*c);
    // Everything that changed while we were away is in the reload; the
    // pending notifications are covered by it.
    if (absl::Status s = Reload(announce); !s.ok()) {
      conn.reset();
      return s;
    }
    ClearPending();
    // A full reload built a whole snapshot beside the old one, which is freed
    // now: give its pages back, so that reconnecting after every database
    // restart does not ratchet the heap up (glibc keeps freed memory).
    ::malloc_trim(0);
    int fd = ::dup(conn->socket());
    if (fd < 0) {
      conn.reset();
      return absl::InternalError("dup of the database socket failed");
    }
    descriptor = std::make_unique<asio::posix::stream_descriptor>(strand, fd);
    pid = conn->backend_pid();
    up = true;
    return absl::OkStatus();
  }
};

ChangeFeed::ChangeFeed(asio::io_context& io, std::string conninfo, SnapshotHolder* holder,
                       ChangeLog* log, ChangeFeedOptions options)
    : impl_(std::make_shared<Impl>(io, std::move(conninfo), holder, log, options)) {}

ChangeFeed::~ChangeFeed() { Stop(); }

absl::Status ChangeFeed::Start() {
  // Runs before the executor's threads touch the feed.
  absl::Status s = impl_->Connect(false);
  if (!s.ok()) return s;
  asio::post(impl_->strand, [self = impl_] {
    if (self->Collect()) self->Wait();
  });
  return absl::OkStatus();
}

void ChangeFeed::Stop() {
  asio::post(impl_->strand, [self = impl_] {
    if (self->stopped) return;
    self->stopped = true;
    self->timer.cancel();
    if (self->descriptor) {
      boost::system::error_code ignored;
      self->descriptor->cancel(ignored);
    }
  });
}

bool ChangeFeed::connected() const { return impl_->up; }
int ChangeFeed::backend_pid() const { return impl_->pid; }

}  // namespace roar::server
