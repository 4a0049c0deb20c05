// Lexical inference for objects ROAR has never observed: nearest known
// objects by Wu–Palmer similarity of their WordNet senses.
#include "read/lexical_inference.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>
#include <unordered_map>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "roar/learners/lexicon.h"

namespace roar::server {

// The nearest known objects of an unknown name (or why there are none).
struct LexicalInference::Neighbourhood {
  absl::Status status;
  std::string sense, note;
  std::vector<std::pair<std::string, double>> neighbours;  // nearest first
};

// The senses of one snapshot's objects, and the answers given from it.
struct LexicalInference::Known {
  uint64_t revision = 0;
  // Object name -> its word's noun senses, most frequent first; objects the
  // lexicon does not know are absent.
  std::unordered_map<std::string, std::vector<learners::SenseId>> senses_of;
  // The known objects by their word's senses (names sorted), in a fixed order.
  std::vector<std::pair<std::vector<learners::SenseId>, std::vector<std::string>>> groups;
  // The senses that choose among an unknown word's senses: the most common
  // most frequent senses of the known objects, at most kContext of them.
  std::vector<learners::SenseId> context;
  std::mutex mu;
  // The neighbours found for an unknown name and category; they depend on
  // the known names only, so they carry over to the next snapshot while no
  // known name comes or goes.
  std::map<std::pair<std::string, std::string>, std::shared_ptr<const Neighbourhood>> near;
  // Answers given for this snapshot, by name, category and whether
  // predictions counted (a robot asks about the same scene object often).
  std::map<std::tuple<std::string, std::string, bool>, std::shared_ptr<const LexicalAnswer>> memo;
};

namespace {

constexpr size_t kContext = 256;
constexpr size_t kMemo = 4096;

// The lexicons loaded in this process, by directory (servers in one process
// share one; it is immutable).
std::shared_ptr<const learners::Lexicon> SharedLexicon(const std::string& dir,
                                                       absl::Status* status) {
  static std::mutex mu;
  static std::map<std::string, std::weak_ptr<const learners::Lexicon>> loaded;
  std::lock_guard lock(mu);
  if (auto l = loaded[dir].lock()) return l;
  auto opened = learners::Lexicon::Open(dir);
  if (!opened.ok()) {
    *status = opened.status();
    return nullptr;
  }
  loaded[dir] = *opened;
  return *opened;
}

bool HasCells(const ObjectEntry& e) { return !e.facts.empty() || !e.inferred.empty(); }

}  // namespace

const LexicalCell* LexicalAnswer::Find(ColumnId column) const {
  auto it = std::lower_bound(cells.begin(), cells.end(), column,
                             [](const LexicalCell& c, ColumnId col) { return c.column < col; });
  return it != cells.end() && it->column == column ? &*it : nullptr;
}

absl::StatusOr<std::unique_ptr<LexicalInference>> LexicalInference::Open(
    LexicalInferenceOptions options) {
  if (options.dir.empty()) options.dir = learners::Lexicon::DefaultDir();
  absl::Status status;
  auto lexicon = SharedLexicon(options.dir, &status);
  if (lexicon == nullptr) return status;
  return std::unique_ptr<LexicalInference>(
      new LexicalInference(std::move(options), std::move(lexicon)));
}

LexicalInference::LexicalInference(LexicalInferenceOptions options,
                                   std::shared_ptr<const learners::Lexicon> lexicon)
    : options_(std::move(options)), lexicon_(std::move(lexicon)) {}

LexicalInference::~LexicalInference() = default;

size_t LexicalInference::senses() const { return lexicon_->size(); }

std::shared_ptr<LexicalInference::Known> LexicalInference::KnownFor(const Snapshot& s) const {
  std::lock_guard lock(mu_);
  if (known_ != nullptr && known_->revision == s.revision) return known_;
  auto next = std::make_shared<Known>();
  next->revision = s.revision;
  // Names looked up before keep their senses (the lexicon is only asked
  // about new ones).
  size_t reused = 0;
  s.ForEachObject([&](const ObjectEntry& e) {
    if (!HasCells(e)) return;
    if (known_ != nullptr) {
      if (auto it = known_->senses_of.find(e.name); it != known_->senses_of.end()) {
        next->senses_of.emplace(e.name, it->second);
        ++reused;
        return;
      }
    }
    std::vector<learners::SenseId> senses = lexicon_->Senses(e.name);
    if (senses.empty()) {
      // A compound WordNet lacks is its head word's ("paring_knife").
      learners::LexicalEntry entry = lexicon_->Lookup(e.name);
      if (entry.sense < 0) return;
      senses = {entry.sense};
    }
    next->senses_of.emplace(e.name, std::move(senses));
  });
  if (known_ != nullptr && reused == known_->senses_of.size() && reused == next->senses_of.size()) {
    std::lock_guard lock(known_->mu);
    next->near = known_->near;
  }
  auto context_of = [&] {
    std::unordered_map<learners::SenseId, size_t> count;
    for (const auto& [name, senses] : next->senses_of) ++count[senses.front()];
    std::vector<std::pair<size_t, learners::SenseId>> by_count;
    for (const auto& [sense, n] : count) by_count.emplace_back(n, sense);
    std::sort(by_count.begin(), by_count.end(), [](const auto& a, const auto& b) {
      return a.first != b.first ? a.first > b.first : a.second < b.second;
    });
    std::vector<learners::SenseId> context;
    for (size_t i = 0; i < by_count.size() && i < kContext; ++i) {
      context.push_back(by_count[i].second);
    }
    return context;
  };
  next->context = context_of();
  std::map<std::vector<learners::SenseId>, std::vector<std::string>> groups;
  for (const auto& [name, senses] : next->senses_of) groups[senses].push_back(name);
  for (auto& [sense, names] : groups) {
    std::sort(names.begin(), names.end());
    next->groups.emplace_back(sense, std::move(names));
  }
  known_ = next;
  return next;
}

std::shared_ptr<const LexicalInference::Neighbourhood> LexicalInference::Near(
    const Known& known, const Snapshot& s, std::string_view name, std::string_view category) const {
  auto out = std::make_shared<Neighbourhood>();
  learners::LexicalEntry entry = lexicon_->Lookup(name, category, known.context);
  if (entry.sense < 0) {
    out->status = absl::NotFoundError(absl::StrCat(
        "object '", std::string(name),
        "' is not known to ROAR, and the lexicon (WordNet) knows neither the word",
        category.empty() ? "" : absl::StrCat(" nor its category '", std::string(category), "'")));
    return out;
  }
  // The nearest known objects, by the similarity of their words to the
  // object's: that of the most similar pair of their noun senses (a known
  // "squash" is the plant as much as the vegetable, and which sense a word's
  // own context picks says little about the pumpkin's). Ties, common among
  // the children of one hypernym, go to the word nearer the sense chosen for
  // the object, then to the name.
  std::vector<learners::SenseId> own = lexicon_->Senses(entry.from_category ? category : name);
  if (std::find(own.begin(), own.end(), entry.sense) == own.end()) own.push_back(entry.sense);
  std::unordered_map<int64_t, double> sims;
  auto similarity = [&](learners::SenseId a, learners::SenseId b) {
    auto [it, fresh] = sims.try_emplace((int64_t{a} << 32) | static_cast<uint32_t>(b));
    // Wu-Palmer is at most 1; a common ancestor that is deeper along another
    // path than its shortest depth must not make it more.
    if (fresh) it->second = std::clamp(lexicon_->Similarity(a, b), 0.0, 1.0);
    return it->second;
  };
  struct Candidate {
    double sim, tie;
    const std::vector<std::string>* names;
  };
  std::vector<Candidate> near;
  for (const auto& [senses, names] : known.groups) {
    double sim = 0, tie = 0;
    for (learners::SenseId k : senses) {
      tie = std::max(tie, similarity(entry.sense, k));
      for (learners::SenseId o : own) sim = std::max(sim, similarity(o, k));
    }
    if (sim >= options_.min_similarity) near.push_back({sim, tie, &names});
  }
  std::stable_sort(near.begin(), near.end(), [](const Candidate& a, const Candidate& b) {
    return a.sim != b.sim ? a.sim > b.sim : a.tie > b.tie;
  });
  for (const auto& [sim, tie, names] : near) {
    for (const std::string& n : *names) {
      if (out->neighbours.size() >= options_.neighbours) break;
      const ObjectEntry* e = s.Find(n);
      if (e == nullptr || !HasCells(*e)) continue;
      out->neighbours.emplace_back(n, sim);
    }
    if (out->neighbours.size() >= options_.neighbours) break;
  }
  if (out->neighbours.empty()) {
    out->status = absl::NotFoundError(absl::StrFormat(
        "object '%s' is not known to ROAR, and no object it knows is like %s in the lexicon "
        "(Wu-Palmer similarity >= %g)",
        std::string(name), entry.sense_name, options_.min_similarity));
    return out;
  }
  // The object's sense is the one of its word's senses that the neighbours
  // are most like in sum (the context's choice when tied): the sense the
  // inference rests on, e.g. the vegetable pumpkin next to known vegetables.
  learners::SenseId best = entry.sense;
  double best_sum = -1;
  for (learners::SenseId o : own) {
    double sum = 0;
    for (const auto& [n, sim] : out->neighbours) {
      double m = 0;
      for (learners::SenseId k : known.senses_of.at(n)) m = std::max(m, similarity(o, k));
      sum += m;
    }
    if (sum > best_sum + 1e-12 || (std::abs(sum - best_sum) <= 1e-12 && o == entry.sense)) {
      best = o;
      best_sum = sum;
    }
  }
  out->note = entry.note;
  if (best != entry.sense) {
    out->note = absl::StrCat(entry.note, "; ", lexicon_->SenseName(best),
                             " is the sense most like the nearest known objects");
  }
  out->sense = lexicon_->SenseName(best);
  return out;
}

absl::StatusOr<std::shared_ptr<const LexicalAnswer>> LexicalInference::Infer(
    const Snapshot& s, std::string_view name, std::string_view category,
    bool include_predictions) const {
  const bool predictions = include_predictions && s.model_version != 0;
  std::shared_ptr<Known> known = KnownFor(s);
  const auto key = std::make_tuple(std::string(name), std::string(category), predictions);
  std::shared_ptr<const Neighbourhood> near;
  {
    std::lock_guard lock(known->mu);
    if (auto it = known->memo.find(key); it != known->memo.end()) return it->second;
    if (auto it = known->near.find({std::get<0>(key), std::get<1>(key)}); it != known->near.end()) {
      near = it->second;
    }
  }
  if (near == nullptr) {
    near = Near(*known, s, name, category);
    std::lock_guard lock(known->mu);
    if (known->near.size() >= kMemo) known->near.clear();
    known->near.emplace(std::make_pair(std::get<0>(key), std::get<1>(key)), near);
  }
  if (!near->status.ok()) return near->status;
  auto answer = std::make_shared<LexicalAnswer>();
  answer->sense = near->sense;
  answer->note = near->note;
  std::vector<const ObjectEntry*> entries;
  for (const auto& [n, sim] : near->neighbours) {
    const ObjectEntry* e = s.Find(n);
    if (e == nullptr) continue;  // cannot be while the known names stay the same
    answer->neighbours.emplace_back(n, sim);
    entries.push_back(e);
  }
  // Every column a neighbour has something in, then per column the
  // similarity-weighted means of the neighbours that have it.
  std::vector<ColumnId> columns;
  for (const ObjectEntry* e : entries) {
    for (const Fact& f : e->facts) columns.push_back(f.column);
    if (predictions) {
      for (const Inferred& p : e->inferred) columns.push_back(p.column);
    }
  }
  std::sort(columns.begin(), columns.end());
  columns.erase(std::unique(columns.begin(), columns.end()), columns.end());
  for (ColumnId c : columns) {
    LexicalCell cell;
    cell.column = c;
    double weight = 0, score = 0, confidence = 0, nearest = 0;
    for (size_t i = 0; i < entries.size(); ++i) {
      const ObjectEntry& e = *entries[i];
      double sc = 0, conf = 0;
      if (const Fact* f = e.FindFact(c); f != nullptr) {
        sc = f->belief.score;
        conf = f->belief.confidence;
      } else if (const Inferred* p = predictions ? e.FindInferred(c) : nullptr; p != nullptr) {
        sc = p->score;
        conf = p->confidence;
      } else {
        continue;
      }
      const double sim = answer->neighbours[i].second;
      weight += sim;
      score += sim * sc;
      confidence += sim * conf;
      nearest = std::max(nearest, sim);
      cell.from.push_back(e.name);
    }
    if (weight <= 0) continue;
    cell.score = score / weight;
    cell.bound = std::min(kLexicalBoundCap, confidence / weight * nearest);
    cell.confidence = std::abs(2 * cell.score - 1) * cell.bound;
    answer->cells.push_back(std::move(cell));
  }
  std::lock_guard lock(known->mu);
  if (known->memo.size() >= kMemo) known->memo.clear();
  known->memo.emplace(key, answer);
  return std::shared_ptr<const LexicalAnswer>(answer);
}

}  // namespace roar::server
