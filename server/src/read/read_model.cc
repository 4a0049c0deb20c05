// The read model's snapshots and their incremental construction.
#include "read/read_model.h"

#include <algorithm>
#include <map>
#include <set>

#include "absl/container/flat_hash_set.h"

namespace roar::server {

int64_t ColumnTable::Find(const std::string& action, const std::string& role) const {
  auto it = by_key.find(Key(action, role));
  return it == by_key.end() ? -1 : static_cast<int64_t>(it->second);
}

int64_t ColumnTable::FindPredicate(const std::string& name) const {
  auto it = by_predicate.find(name);
  return it == by_predicate.end() ? -1 : static_cast<int64_t>(it->second);
}

const Fact* ObjectEntry::FindFact(ColumnId column) const {
  auto it = std::lower_bound(fact_columns.begin(), fact_columns.end(), column);
  return it != fact_columns.end() && *it == column ? &facts[it - fact_columns.begin()] : nullptr;
}

const Inferred* ObjectEntry::FindInferred(ColumnId column) const {
  auto it = std::lower_bound(inferred_columns.begin(), inferred_columns.end(), column);
  return it != inferred_columns.end() && *it == column ? &inferred[it - inferred_columns.begin()]
                                                       : nullptr;
}

void ObjectEntry::Index() {
  fact_columns.resize(facts.size());
  for (size_t i = 0; i < facts.size(); ++i) fact_columns[i] = facts[i].column;
  inferred_columns.resize(inferred.size());
  for (size_t i = 0; i < inferred.size(); ++i) inferred_columns[i] = inferred[i].column;
}

size_t NameHash(std::string_view name) {
  // FNV-1a: stable, and unrelated to the maps' own (seeded) hash.
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : name) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return static_cast<size_t>(h ^ (h >> 32));
}

namespace {
size_t ObjectShardOf(std::string_view name) { return NameHash(name) % kObjectShards; }

// The distinct columns an entry has something in (facts or predictions).
void EntryColumns(const ObjectEntry& e, std::vector<ColumnId>* out) {
  out->clear();
  out->reserve(e.facts.size() + e.inferred.size());
  for (const auto& f : e.facts) out->push_back(f.column);
  for (const auto& f : e.inferred) out->push_back(f.column);
  std::sort(out->begin(), out->end());
  out->erase(std::unique(out->begin(), out->end()), out->end());
}

void SortInferred(std::vector<Inferred>* v) {
  std::sort(v->begin(), v->end(),
            [](const Inferred& a, const Inferred& b) { return a.column < b.column; });
}

// One change of a posting list: object `id` enters (add) or leaves column c.
struct PostingEdit {
  ColumnId column;
  uint32_t id;
  bool add;
  bool operator<(const PostingEdit& o) const {
    return column != o.column ? column < o.column : id < o.id;
  }
};
}  // namespace

const std::shared_ptr<const ObjectEntry>* Snapshot::Slot(const std::string& name) const {
  const ObjectMap* m = Shard(ObjectShardOf(name));
  if (!m) return nullptr;
  auto it = m->find(name);
  return it == m->end() ? nullptr : &it->second;
}

const ObjectEntry* Snapshot::Find(const std::string& name) const {
  const auto* slot = Slot(name);
  return slot == nullptr ? nullptr : slot->get();
}

std::shared_ptr<const ObjectEntry> Snapshot::FindShared(const std::string& name) const {
  const auto* slot = Slot(name);
  return slot == nullptr ? nullptr : *slot;
}

void Snapshot::Prefetch(const std::string& name) const {
  const ObjectMap* m = Shard(ObjectShardOf(name));
  if (m) m->prefetch(name);
}

SnapshotBuilder::SnapshotBuilder(std::shared_ptr<const Snapshot> base) : base_(std::move(base)) {
  model_version_ = base_->model_version;
}

ColumnTable& SnapshotBuilder::MutableColumns() {
  if (!columns_) columns_ = std::make_shared<ColumnTable>(*base_->columns);
  return *columns_;
}

ColumnId SnapshotBuilder::Intern(const std::string& action, const std::string& role) {
  const ColumnTable& current = columns_ ? *columns_ : *base_->columns;
  if (int64_t id = current.Find(action, role); id >= 0) return static_cast<ColumnId>(id);
  ColumnTable& t = MutableColumns();
  auto id = static_cast<ColumnId>(t.columns.size());
  t.columns.emplace_back(action, role);
  t.predicate.emplace_back();
  t.by_key.emplace(ColumnTable::Key(action, role), id);
  return id;
}

ObjectEntry& SnapshotBuilder::Mutable(const std::string& object) {
  removed_.erase(object);
  auto it = changed_.find(object);
  if (it != changed_.end()) return *it->second;
  std::shared_ptr<ObjectEntry> entry;
  if (const ObjectEntry* old = base_->Find(object); old != nullptr) {
    entry = std::make_shared<ObjectEntry>(*old);
  } else {
    entry = std::make_shared<ObjectEntry>();
    entry->name = object;
  }
  return *changed_.emplace(object, std::move(entry)).first->second;
}

void SnapshotBuilder::AddObject(const std::string& name) {
  if (base_->Find(name) == nullptr || removed_.count(name)) Mutable(name);
}

void SnapshotBuilder::SetFacts(const std::string& object, std::vector<CellFact> facts) {
  ObjectEntry& e = Mutable(object);
  e.facts.clear();
  e.facts.reserve(facts.size());
  for (auto& f : facts) e.facts.push_back(Fact{Intern(f.action, f.role), f.belief});
  std::sort(e.facts.begin(), e.facts.end(),
            [](const Fact& a, const Fact& b) { return a.column < b.column; });
}

void SnapshotBuilder::SetCells(const std::string& object,
                               const std::set<std::pair<std::string, std::string>>& cells,
                               std::vector<CellFact> facts) {
  ObjectEntry& e = Mutable(object);
  // Named cells of columns nobody has yet hold no fact here either: only a
  // fact makes a new column.
  const ColumnTable& table = columns_ ? *columns_ : *base_->columns;
  std::vector<ColumnId> named;
  named.reserve(cells.size());
  for (const auto& [action, role] : cells) {
    if (const int64_t c = table.Find(action, role); c >= 0)
      named.push_back(static_cast<ColumnId>(c));
  }
  std::sort(named.begin(), named.end());
  std::erase_if(e.facts, [&](const Fact& f) {
    return std::binary_search(named.begin(), named.end(), f.column);
  });
  for (auto& f : facts) {
    if (cells.count({f.action, f.role}))
      e.facts.push_back(Fact{Intern(f.action, f.role), f.belief});
  }
  std::sort(e.facts.begin(), e.facts.end(),
            [](const Fact& a, const Fact& b) { return a.column < b.column; });
}

void SnapshotBuilder::SetPredictions(const std::string& object,
                                     std::vector<CellPrediction> predictions) {
  Mutable(object);
  auto& v = object_predictions_[object];
  v.clear();
  for (auto& p : predictions) v.push_back(Inferred{Intern(p.action, p.role), p.score, p.confidence});
  SortInferred(&v);
}

void SnapshotBuilder::RemoveObject(const std::string& name) {
  changed_.erase(name);
  object_predictions_.erase(name);
  if (base_->Find(name) != nullptr) removed_.insert(name);
}

void SnapshotBuilder::SetPredicates(
    std::vector<std::tuple<std::string, std::string, std::string>> predicates) {
  for (const auto& [action, role, name] : predicates) Intern(action, role);
  const std::vector<std::string> before = (columns_ ? *columns_ : *base_->columns).predicate;
  ColumnTable& t = MutableColumns();
  std::fill(t.predicate.begin(), t.predicate.end(), std::string());
  t.by_predicate.clear();
  for (const auto& [action, role, name] : predicates) {
    ColumnId id = static_cast<ColumnId>(t.Find(action, role));
    t.predicate[id] = name;
    t.by_predicate[name] = id;
  }
  // Replies name predicates: the objects with something in a column whose
  // name changed get a fresh entry (and reply cache); no other.
  for (size_t c = 0; c < base_->postings.size() && c < before.size(); ++c) {
    if (before[c] == t.predicate[c] || !base_->postings[c]) continue;
    base_->ForEachPosted(c, [&](const ObjectEntry* e) {
      if (!removed_.count(e->name)) Mutable(e->name);
    });
  }
}

void SnapshotBuilder::SetModel(int64_t version, std::vector<CellPrediction> predictions) {
  model_changed_ = true;
  model_version_ = version;
  model_predictions_.clear();
  for (auto& p : predictions) {
    ColumnId c = Intern(p.action, p.role);
    model_predictions_[p.object].push_back(Inferred{c, p.score, p.confidence});
  }
}

void SnapshotBuilder::AddModelPredictions(const std::string& object,
                                          std::vector<CellPrediction> predictions) {
  auto& v = model_predictions_[object];
  for (auto& p : predictions) v.push_back(Inferred{Intern(p.action, p.role), p.score, p.confidence});
}

std::shared_ptr<Snapshot> SnapshotBuilder::Build(uint64_t revision) {
  auto snap = std::make_shared<Snapshot>();
  snap->revision = revision;
  snap->model_version = model_version_;
  snap->columns = columns_ ? std::shared_ptr<const ColumnTable>(columns_) : base_->columns;
  const size_t ncols = snap->columns->columns.size();

  if (model_changed_) {
    // Every object's predictions change: each gets a fresh entry, and
    // objects the model alone knows are added.
    base_->ForEachObject([&](const ObjectEntry& e) {
      if (!removed_.count(e.name) && !changed_.count(e.name)) Mutable(e.name);
    });
    for (auto& [name, preds] : model_predictions_) Mutable(name);
    for (auto& [name, entry] : changed_) {
      auto it = model_predictions_.find(name);
      entry->inferred =
          it == model_predictions_.end() ? std::vector<Inferred>{} : std::move(it->second);
      SortInferred(&entry->inferred);
    }
  } else {
    for (auto& [name, preds] : object_predictions_) {
      auto it = changed_.find(name);
      if (it != changed_.end()) it->second->inferred = std::move(preds);
    }
  }
  for (auto& [name, entry] : changed_) entry->Index();

  if (full_rebuild_ || model_changed_) {
    // Everything from scratch: every map, chunk and posting is new. Objects
    // keep their ids; new ones get the next.
    snap->next_id = base_->next_id;
    std::vector<std::shared_ptr<ObjectMap>> maps(kObjectShards);
    std::vector<std::shared_ptr<IdChunk>> chunks;
    std::vector<std::vector<PostingShard>> posted(ncols);
    std::vector<ColumnId> cols;
    auto add = [&](const std::string& name, std::shared_ptr<const ObjectEntry> e) {
      auto& m = maps[ObjectShardOf(name)];
      if (!m) m = std::make_shared<ObjectMap>();
      size_t chunk = e->id / kIdChunk;
      if (chunk >= chunks.size()) chunks.resize(chunk + 1);
      if (!chunks[chunk]) {
        chunks[chunk] = std::make_shared<IdChunk>();
        chunks[chunk]->fill(nullptr);
      }
      (*chunks[chunk])[e->id % kIdChunk] = e.get();
      EntryColumns(*e, &cols);
      size_t ps = e->id / kIdsPerPostingShard;
      for (ColumnId c : cols) {
        if (posted[c].size() <= ps) posted[c].resize(ps + 1);
        posted[c][ps].push_back(e->id);
      }
      m->emplace(name, std::move(e));
      ++snap->object_count;
    };
    for (size_t i = 0; i < kObjectShards; ++i) {
      const ObjectMap* m = base_->Shard(i);
      if (!m) continue;
      for (const auto& [name, e] : *m) {
        if (!removed_.count(name) && !changed_.count(name)) add(name, e);
      }
    }
    for (auto& [name, e] : changed_) {
      if (base_->Find(name) == nullptr) e->id = snap->next_id++;
      add(name, e);
    }
    for (size_t g = 0; g < snap->groups.size(); ++g) {
      std::shared_ptr<ShardGroup> group;
      for (size_t k = 0; k < kShardGroup; ++k) {
        auto& m = maps[g * kShardGroup + k];
        if (!m) continue;
        if (!group) group = std::make_shared<ShardGroup>();
        group->maps[k] = std::move(m);
      }
      snap->groups[g] = std::move(group);
    }
    snap->by_id.assign(chunks.begin(), chunks.end());
    snap->postings.resize(ncols);
    for (size_t c = 0; c < ncols; ++c) {
      if (posted[c].empty()) continue;
      auto p = std::make_shared<Posting>();
      p->shards.resize(posted[c].size());
      for (size_t ps = 0; ps < posted[c].size(); ++ps) {
        if (posted[c][ps].empty()) continue;
        std::sort(posted[c][ps].begin(), posted[c][ps].end());
        p->size += posted[c][ps].size();
        p->shards[ps] = std::make_shared<const PostingShard>(std::move(posted[c][ps]));
      }
      snap->postings[c] = std::move(p);
    }
    return snap;
  }

  // Incremental: copy the object shards, id chunks and posting shards a
  // change touches; posting lists change only where an object gains or
  // loses a column.
  snap->groups = base_->groups;
  snap->by_id = base_->by_id;
  snap->next_id = base_->next_id;
  snap->object_count = base_->object_count;
  absl::flat_hash_map<size_t, std::shared_ptr<ObjectMap>> maps;
  absl::flat_hash_map<size_t, std::shared_ptr<IdChunk>> chunks;
  auto shard = [&](size_t i) -> ObjectMap& {
    auto& m = maps[i];
    if (!m) m = base_->Shard(i) ? std::make_shared<ObjectMap>(*base_->Shard(i))
                                : std::make_shared<ObjectMap>();
    return *m;
  };
  auto slot = [&](uint32_t id) -> const ObjectEntry*& {
    size_t i = id / kIdChunk;
    auto& c = chunks[i];
    if (!c) {
      c = std::make_shared<IdChunk>();
      if (i < base_->by_id.size() && base_->by_id[i]) {
        *c = *base_->by_id[i];
      } else {
        c->fill(nullptr);
      }
    }
    return (*c)[id % kIdChunk];
  };
  std::vector<PostingEdit> edits;
  std::vector<ColumnId> before, after;
  for (const auto& name : removed_) {
    const ObjectEntry* old = base_->Find(name);
    if (old == nullptr) continue;
    EntryColumns(*old, &before);
    for (ColumnId c : before) edits.push_back({c, old->id, false});
    slot(old->id) = nullptr;
    shard(ObjectShardOf(name)).erase(name);
    --snap->object_count;
  }
  for (auto& [name, e] : changed_) {
    const ObjectEntry* old = base_->Find(name);
    before.clear();
    if (old != nullptr) {
      e->id = old->id;
      EntryColumns(*old, &before);
    } else {
      e->id = snap->next_id++;
      ++snap->object_count;
    }
    EntryColumns(*e, &after);
    // Columns gained and lost (both sorted).
    size_t i = 0, j = 0;
    while (i < before.size() || j < after.size()) {
      if (j == after.size() || (i < before.size() && before[i] < after[j])) {
        edits.push_back({before[i++], e->id, false});
      } else if (i == before.size() || after[j] < before[i]) {
        edits.push_back({after[j++], e->id, true});
      } else {
        ++i;
        ++j;
      }
    }
    slot(e->id) = e.get();
    shard(ObjectShardOf(name)).insert_or_assign(name, e);
  }
  absl::flat_hash_map<size_t, std::shared_ptr<ShardGroup>> groups;
  for (auto& [i, m] : maps) {
    auto& g = groups[i / kShardGroup];
    if (!g) {
      const auto& old = base_->groups[i / kShardGroup];
      g = old ? std::make_shared<ShardGroup>(*old) : std::make_shared<ShardGroup>();
    }
    g->maps[i % kShardGroup] = m->empty() ? nullptr : std::move(m);
  }
  for (auto& [gi, g] : groups) snap->groups[gi] = std::move(g);
  size_t nchunks = (snap->next_id + kIdChunk - 1) / kIdChunk;
  if (snap->by_id.size() < nchunks) snap->by_id.resize(nchunks);
  for (auto& [i, c] : chunks) snap->by_id[i] = std::move(c);

  snap->postings = base_->postings;
  snap->postings.resize(ncols);
  std::sort(edits.begin(), edits.end());
  for (size_t k = 0; k < edits.size();) {
    const ColumnId c = edits[k].column;
    auto posting = snap->postings[c] ? std::make_shared<Posting>(*snap->postings[c])
                                     : std::make_shared<Posting>();
    while (k < edits.size() && edits[k].column == c) {
      const size_t ps = edits[k].id / kIdsPerPostingShard;
      if (posting->shards.size() <= ps) posting->shards.resize(ps + 1);
      auto fresh = posting->shards[ps] ? std::make_shared<PostingShard>(*posting->shards[ps])
                                       : std::make_shared<PostingShard>();
      posting->size -= fresh->size();
      // Edits of one shard, by id: removals first, then a merge of additions.
      size_t end = k;
      while (end < edits.size() && edits[end].column == c &&
             edits[end].id / kIdsPerPostingShard == ps) {
        ++end;
      }
      PostingShard adds;
      for (size_t x = k; x < end; ++x) {
        if (edits[x].add) {
          adds.push_back(edits[x].id);
        } else {
          auto it = std::lower_bound(fresh->begin(), fresh->end(), edits[x].id);
          if (it != fresh->end() && *it == edits[x].id) fresh->erase(it);
        }
      }
      if (!adds.empty()) {
        PostingShard merged;
        merged.reserve(fresh->size() + adds.size());
        std::merge(fresh->begin(), fresh->end(), adds.begin(), adds.end(),
                   std::back_inserter(merged));
        *fresh = std::move(merged);
      }
      posting->size += fresh->size();
      posting->shards[ps] = fresh->empty() ? nullptr : std::shared_ptr<const PostingShard>(fresh);
      k = end;
    }
    snap->postings[c] = posting->size == 0 ? nullptr : std::shared_ptr<const Posting>(posting);
  }
  return snap;
}

}  // namespace roar::server
