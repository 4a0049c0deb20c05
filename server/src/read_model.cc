// The read model's snapshots and their incremental construction.
#include "read_model.h"

#include <algorithm>
#include <set>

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

const ObjectEntry* Snapshot::Find(const std::string& name) const {
  auto it = objects.find(name);
  return it == objects.end() ? nullptr : it->second.get();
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
  if (base_->Find(name) == nullptr) Mutable(name);
}

void SnapshotBuilder::SetFacts(const std::string& object, std::vector<CellFact> facts) {
  ObjectEntry& e = Mutable(object);
  e.facts.clear();
  e.facts.reserve(facts.size());
  for (auto& f : facts) e.facts.push_back(Fact{Intern(f.action, f.role), f.belief});
  std::sort(e.facts.begin(), e.facts.end(),
            [](const Fact& a, const Fact& b) { return a.column < b.column; });
}

void SnapshotBuilder::SetPredicates(
    std::vector<std::tuple<std::string, std::string, std::string>> predicates) {
  // Replies name predicates: every object gets a fresh entry (and cache).
  for (const auto& [name, entry] : base_->objects) Mutable(name);
  for (const auto& [action, role, name] : predicates) Intern(action, role);
  ColumnTable& t = MutableColumns();
  std::fill(t.predicate.begin(), t.predicate.end(), std::string());
  t.by_predicate.clear();
  for (const auto& [action, role, name] : predicates) {
    ColumnId id = static_cast<ColumnId>(t.Find(action, role));
    t.predicate[id] = name;
    t.by_predicate[name] = id;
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

std::shared_ptr<Snapshot> SnapshotBuilder::Build(uint64_t revision) {
  auto snap = std::make_shared<Snapshot>();
  snap->revision = revision;
  snap->model_version = model_version_;
  snap->columns = columns_ ? std::shared_ptr<const ColumnTable>(columns_) : base_->columns;
  snap->objects = base_->objects;
  const size_t ncols = snap->columns->columns.size();

  if (model_changed_) {
    // Every object's predictions change: give each a fresh entry.
    for (auto& [name, entry] : snap->objects) {
      if (!changed_.count(name)) changed_.emplace(name, std::make_shared<ObjectEntry>(*entry));
    }
    for (auto& [name, preds] : model_predictions_) Mutable(name);
    for (auto& [name, entry] : changed_) {
      auto it = model_predictions_.find(name);
      entry->inferred =
          it == model_predictions_.end() ? std::vector<Inferred>{} : std::move(it->second);
      std::sort(entry->inferred.begin(), entry->inferred.end(),
                [](const Inferred& a, const Inferred& b) { return a.column < b.column; });
    }
  }

  // Columns whose postings change: every column a changed object had or has.
  std::vector<char> touched(ncols, model_changed_ ? 1 : 0);
  std::set<std::string> changed_names;
  for (const auto& [name, entry] : changed_) {
    changed_names.insert(name);
    if (const ObjectEntry* old = base_->Find(name); old != nullptr) {
      for (const auto& f : old->facts) touched[f.column] = 1;
      for (const auto& f : old->inferred) touched[f.column] = 1;
    }
    for (const auto& f : entry->facts) touched[f.column] = 1;
    for (const auto& f : entry->inferred) touched[f.column] = 1;
  }
  for (auto& [name, entry] : changed_) {
    entry->Index();
    snap->objects[name] = entry;
  }

  snap->postings = base_->postings;
  snap->postings.resize(ncols);
  std::vector<std::vector<const ObjectEntry*>> fresh(ncols);
  for (size_t c = 0; c < ncols; ++c) {
    if (!touched[c]) continue;
    if (!model_changed_ && snap->postings[c]) {
      for (const ObjectEntry* e : *snap->postings[c]) {
        if (!changed_names.count(e->name)) fresh[c].push_back(e);
      }
    }
  }
  auto add = [&](const ObjectEntry* e) {
    ColumnId last = static_cast<ColumnId>(-1);
    // facts and inferred are each sorted; a column may be in both.
    std::vector<ColumnId> cols;
    cols.reserve(e->facts.size() + e->inferred.size());
    for (const auto& f : e->facts) cols.push_back(f.column);
    for (const auto& f : e->inferred) cols.push_back(f.column);
    std::sort(cols.begin(), cols.end());
    for (ColumnId c : cols) {
      if (c != last && touched[c]) fresh[c].push_back(e);
      last = c;
    }
  };
  if (model_changed_) {
    for (const auto& [name, entry] : snap->objects) add(entry.get());
  } else {
    for (const auto& [name, entry] : changed_) add(entry.get());
  }
  for (size_t c = 0; c < ncols; ++c) {
    if (!touched[c]) continue;
    std::sort(fresh[c].begin(), fresh[c].end(),
              [](const ObjectEntry* a, const ObjectEntry* b) { return a->name < b->name; });
    snap->postings[c] =
        std::make_shared<const std::vector<const ObjectEntry*>>(std::move(fresh[c]));
  }
  return snap;
}

}  // namespace roar::server
