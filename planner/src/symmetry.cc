// Interchangeable objects and the representatives of states under their swaps.
#include "symmetry.h"

#include <algorithm>
#include <map>
#include <unordered_map>
#include <unordered_set>

#include "roar/planner/heuristic.h"

namespace roar::planner {
namespace {

// An atom or function term as {kind, predicate or function, args...}.
using Key = std::vector<int>;
constexpr int kAtom = 0;
constexpr int kValue = 1;

struct KeyHash {
  size_t operator()(const Key& k) const {
    uint64_t h = 0x9e3779b97f4a7c15ULL;
    for (int x : k) {
      h ^= static_cast<uint64_t>(static_cast<uint32_t>(x)) + 0x9e3779b97f4a7c15ULL + (h << 6) +
           (h >> 2);
    }
    return static_cast<size_t>(h);
  }
};

Key MakeKey(int kind, int head, const std::vector<int>& args) {
  Key k{kind, head};
  k.insert(k.end(), args.begin(), args.end());
  return k;
}

// `k` with objects a and b exchanged.
Key Swapped(const Key& k, int a, int b) {
  Key s = k;
  for (size_t i = 2; i < s.size(); ++i) {
    if (s[i] == a) {
      s[i] = b;
    } else if (s[i] == b) {
      s[i] = a;
    }
  }
  return s;
}

inline void Flip(uint64_t* words, int f) { words[f >> 6] ^= uint64_t{1} << (f & 63); }

// Compares two signatures of w words: negative, zero or positive.
template <typename It>
int Compare(It a, It b, size_t w) {
  for (size_t i = 0; i < w; ++i, ++a, ++b) {
    if (*a != *b) return *a < *b ? -1 : 1;
  }
  return 0;
}

}  // namespace

StateSymmetries StateSymmetries::Find(const Task& task, int64_t max_checks) {
  StateSymmetries out;
  if (task.domain == nullptr || task.problem == nullptr) return out;
  if (task.HasArtificialOperators()) return out;
  const Problem& problem = *task.problem;
  const int n = static_cast<int>(problem.objects.size());
  const int first = static_cast<int>(task.domain->constants.size());

  // The initial state (static atoms included), function values, ground
  // facts and the goal, with the places each object occurs in.
  std::vector<Key> init_keys;
  std::unordered_set<Key, KeyHash> init;
  std::vector<std::pair<Key, double>> value_keys;
  std::unordered_map<Key, double, KeyHash> values;
  std::unordered_map<Key, int, KeyHash> fact_id;
  std::vector<std::vector<int>> occ_init(n), occ_value(n), occ_goal(n), facts_of(n);
  std::vector<std::vector<int64_t>> signature(n);
  auto note = [&](const std::vector<int>& args, int kind, int head, int index,
                  std::vector<std::vector<int>>* occ) {
    for (size_t i = 0; i < args.size(); ++i) {
      int o = args[i];
      if (o < 0 || o >= n) continue;
      if (occ != nullptr && (occ->at(o).empty() || occ->at(o).back() != index)) {
        occ->at(o).push_back(index);
      }
      signature[o].push_back((int64_t{kind} << 48) | (int64_t{head} << 16) | int64_t(i));
    }
  };
  for (const GroundAtom& a : problem.init) {
    Key k = MakeKey(kAtom, a.predicate, a.args);
    if (!init.insert(k).second) continue;
    note(a.args, kAtom, a.predicate, static_cast<int>(init_keys.size()), &occ_init);
    init_keys.push_back(std::move(k));
  }
  for (const FunctionValue& v : problem.init_values) {
    Key k = MakeKey(kValue, v.function, v.args);
    note(v.args, kValue, v.function, static_cast<int>(value_keys.size()), &occ_value);
    values[k] = v.value;
    value_keys.emplace_back(std::move(k), v.value);
  }
  std::vector<char> goal_mark(task.facts.size(), 0);
  for (int f : task.goal_pos) goal_mark[f] = 1;
  for (int f : task.goal_neg) goal_mark[f] = 2;
  for (size_t f = 0; f < task.facts.size(); ++f) {
    const GroundAtom& a = task.facts[f];
    if (a.predicate < 0) return out;  // artificial facts: no symmetry
    fact_id[MakeKey(kAtom, a.predicate, a.args)] = static_cast<int>(f);
    for (int o : a.args) {
      if (o >= 0 && o < n && (facts_of[o].empty() || facts_of[o].back() != int(f))) {
        facts_of[o].push_back(static_cast<int>(f));
      }
    }
    if (goal_mark[f] != 0) {
      note(a.args, 2 + goal_mark[f], a.predicate, static_cast<int>(f), &occ_goal);
    }
  }

  // Whether swapping a and b leaves the initial state and the goal as they are.
  int64_t checks = 0;
  auto interchangeable = [&](int a, int b) {
    ++checks;
    for (int o : {a, b}) {
      for (int i : occ_init[o]) {
        if (!init.contains(Swapped(init_keys[i], a, b))) return false;
      }
      for (int i : occ_value[o]) {
        auto it = values.find(Swapped(value_keys[i].first, a, b));
        if (it == values.end() || it->second != value_keys[i].second) return false;
      }
      for (int f : occ_goal[o]) {
        const GroundAtom& atom = task.facts[f];
        auto it = fact_id.find(Swapped(MakeKey(kAtom, atom.predicate, atom.args), a, b));
        if (it == fact_id.end() || goal_mark[it->second] != goal_mark[f]) return false;
      }
    }
    return true;
  };

  // Objects alike (type and where they occur) are compared with the first
  // member of each class found so far: swaps within a class compose.
  std::map<std::vector<int64_t>, std::vector<int>> alike;
  for (int o = first; o < n; ++o) {
    std::vector<int64_t> s = std::move(signature[o]);
    std::sort(s.begin(), s.end());
    s.insert(s.begin(), problem.objects[o].type);
    alike[std::move(s)].push_back(o);
  }
  std::vector<std::vector<int>> classes;
  for (auto& [sig, objects] : alike) {
    if (objects.size() < 2) continue;
    std::vector<std::vector<int>> found;
    for (int o : objects) {
      bool placed = false;
      for (auto& c : found) {
        if (checks >= max_checks) break;
        if (interchangeable(c.front(), o)) {
          c.push_back(o);
          placed = true;
          break;
        }
      }
      if (!placed) found.push_back({o});
    }
    for (auto& c : found) {
      if (c.size() >= 2) classes.push_back(std::move(c));
    }
  }

  // Each class's swaps of neighbours, as pairs of facts, and its facts by
  // member and template (the fact with the member's place left open).
  std::vector<int> member_of(n, -1);
  for (const std::vector<int>& c : classes) {
    std::vector<std::vector<std::pair<int, int>>> gens;
    bool ok = true;
    for (size_t i = 0; i + 1 < c.size() && ok; ++i) {
      int a = c[i], b = c[i + 1];
      std::vector<int> touched = facts_of[a];
      touched.insert(touched.end(), facts_of[b].begin(), facts_of[b].end());
      std::sort(touched.begin(), touched.end());
      touched.erase(std::unique(touched.begin(), touched.end()), touched.end());
      std::vector<std::pair<int, int>> pairs;
      for (int f : touched) {
        const GroundAtom& atom = task.facts[f];
        auto it = fact_id.find(Swapped(MakeKey(kAtom, atom.predicate, atom.args), a, b));
        if (it == fact_id.end()) {
          ok = false;  // reachability broke the symmetry: leave the class out
          break;
        }
        if (it->second > f) pairs.emplace_back(f, it->second);
      }
      std::sort(pairs.begin(), pairs.end());
      gens.push_back(std::move(pairs));
    }
    if (!ok) continue;
    Class cls;
    cls.members = static_cast<int>(c.size());
    cls.objects = c;
    for (size_t j = 0; j < c.size(); ++j) member_of[c[j]] = static_cast<int>(j);
    std::map<Key, int> templates;
    std::vector<std::pair<int, int>> slot_of;  // (member, template) per fact seen
    std::vector<int> slot_fact;
    cls.sortable = true;
    for (size_t j = 0; j < c.size() && cls.sortable; ++j) {
      for (int f : facts_of[c[j]]) {
        const GroundAtom& atom = task.facts[f];
        Key t = MakeKey(kAtom, atom.predicate, atom.args);
        for (size_t i = 2; i < t.size(); ++i) {
          if (t[i] == c[j]) {
            t[i] = -1;
          } else if (t[i] >= 0 && t[i] < n && member_of[t[i]] >= 0) {
            cls.sortable = false;  // a fact names two members
          }
        }
        auto [it, fresh] = templates.emplace(std::move(t), static_cast<int>(templates.size()));
        slot_of.emplace_back(static_cast<int>(j), it->second);
        slot_fact.push_back(f);
      }
    }
    for (int o : c) member_of[o] = -1;
    if (cls.sortable) {
      cls.templates = static_cast<int>(templates.size());
      cls.slots.assign(static_cast<size_t>(cls.members) * cls.templates, -1);
      for (size_t i = 0; i < slot_of.size(); ++i) {
        cls.slots[static_cast<size_t>(slot_of[i].first) * cls.templates + slot_of[i].second] =
            slot_fact[i];
      }
    }
    out.symmetric_objects_ += cls.members;
    for (auto& g : gens) {
      if (g.empty()) continue;
      if (!cls.sortable) cls.generators.push_back(static_cast<int>(out.generators_.size()));
      out.generators_.push_back(std::move(g));
    }
    out.classes_.push_back(std::move(cls));
  }
  out.class_of_.assign(n, -1);
  out.position_of_.assign(n, -1);
  int offset = 0;
  for (size_t ci = 0; ci < out.classes_.size(); ++ci) {
    const Class& cls = out.classes_[ci];
    out.offset_.push_back(offset);
    offset += cls.members;
    if (!cls.sortable) continue;
    for (int j = 0; j < cls.members; ++j) {
      out.class_of_[cls.objects[j]] = static_cast<int>(ci);
      out.position_of_[cls.objects[j]] = j;
    }
  }
  out.group_order_.assign(offset, 0);
  out.group_start_.assign(offset, 0);
  return out;
}

size_t StateSymmetries::Signatures(const Class& c, const uint64_t* words) const {
  const size_t w = (static_cast<size_t>(c.templates) + 63) / 64;
  const size_t k = static_cast<size_t>(c.members);
  signatures_.assign(k * w, 0);
  for (size_t j = 0; j < k; ++j) {
    for (int t = 0; t < c.templates; ++t) {
      int f = c.slots[j * c.templates + t];
      if (f >= 0 && Holds(words, f)) signatures_[j * w + t / 64] |= uint64_t{1} << (63 - t % 64);
    }
  }
  return w;
}

void StateSymmetries::Prepare(const uint64_t* words) const {
  for (size_t ci = 0; ci < classes_.size(); ++ci) {
    const Class& c = classes_[ci];
    if (!c.sortable) continue;
    const size_t w = Signatures(c, words);
    const size_t k = static_cast<size_t>(c.members);
    auto sig = [&](int j) { return signatures_.begin() + static_cast<std::ptrdiff_t>(j * w); };
    int* order = group_order_.data() + offset_[ci];
    int* start = group_start_.data() + offset_[ci];
    for (size_t j = 0; j < k; ++j) order[j] = static_cast<int>(j);
    std::sort(order, order + k, [&](int a, int b) {
      int c = Compare(sig(a), sig(b), w);
      return c != 0 ? c < 0 : a < b;
    });
    for (size_t i = 0; i < k; ++i) {
      bool same = i > 0 && std::equal(sig(order[i]), sig(order[i]) + static_cast<std::ptrdiff_t>(w),
                                      sig(order[i - 1]));
      start[order[i]] = same ? start[order[i - 1]] : static_cast<int>(i);
    }
  }
}

bool StateSymmetries::IsRedundant(const GroundOperator& op) const {
  if (class_of_.empty()) return false;
  seen_.clear();  // (object, its group's start) of the operator so far
  for (int o : op.args) {
    if (o < 0 || o >= static_cast<int>(class_of_.size())) continue;
    int ci = class_of_[o];
    if (ci < 0) continue;
    const int start = group_start_[offset_[ci] + position_of_[o]];
    const int key = offset_[ci] + start;
    int distinct = 0;
    bool again = false;
    for (auto [obj, k] : seen_) {
      if (k != key) continue;
      if (obj == o) again = true;
      ++distinct;
    }
    if (again) continue;
    const int expected = classes_[ci].objects[group_order_[offset_[ci] + start + distinct]];
    if (o != expected) return true;
    seen_.emplace_back(o, key);
  }
  return false;
}

void StateSymmetries::Apply(int g, uint64_t* words, std::vector<int>* from) const {
  for (auto [p, q] : generators_[g]) {
    if (Holds(words, p) != Holds(words, q)) {
      Flip(words, p);
      Flip(words, q);
    }
    if (from != nullptr) std::swap((*from)[p], (*from)[q]);
  }
}

bool StateSymmetries::Bubble(const Class& c, uint64_t* words, std::vector<int>* from) const {
  // Each swap applied makes the state larger (the first differing pair
  // decides: a 1 moves to the lower fact), so this ends.
  bool any = false;
  for (bool changed = true; changed;) {
    changed = false;
    for (int g : c.generators) {
      for (auto [p, q] : generators_[g]) {
        bool bp = Holds(words, p), bq = Holds(words, q);
        if (bp == bq) continue;
        if (!bp) {
          Apply(g, words, from);
          changed = any = true;
        }
        break;
      }
    }
  }
  return any;
}

bool StateSymmetries::Sort(const Class& c, uint64_t* words, std::vector<int>* from) const {
  // Members in descending order of what they hold.
  const size_t w = Signatures(c, words);
  const size_t k = static_cast<size_t>(c.members);
  order_.resize(k);
  for (size_t j = 0; j < k; ++j) order_[j] = static_cast<int>(j);
  auto sig = [&](int j) { return signatures_.begin() + static_cast<std::ptrdiff_t>(j * w); };
  std::sort(order_.begin(), order_.end(), [&](int a, int b) {
    int c = Compare(sig(a), sig(b), w);
    return c != 0 ? c > 0 : a < b;
  });
  bool identity = true;
  for (size_t j = 0; j < k && identity; ++j) identity = order_[j] == static_cast<int>(j);
  if (identity) return false;
  // Member order_[j]'s facts move to member j's slots.
  if (from != nullptr) {
    moved_from_.assign(c.slots.size(), -1);
    for (size_t j = 0; j < k; ++j) {
      const size_t src = static_cast<size_t>(order_[j]);
      for (int t = 0; t < c.templates; ++t) {
        int s = c.slots[src * c.templates + t];
        if (s >= 0) moved_from_[j * c.templates + t] = (*from)[s];
      }
    }
  }
  for (size_t j = 0; j < k; ++j) {
    const size_t src = static_cast<size_t>(order_[j]);
    for (int t = 0; t < c.templates; ++t) {
      int f = c.slots[j * c.templates + t];
      if (f < 0) continue;
      bool bit = (signatures_[src * w + t / 64] >> (63 - t % 64)) & 1;
      if (bit != Holds(words, f)) Flip(words, f);
      if (from != nullptr && moved_from_[j * c.templates + t] >= 0) {
        (*from)[f] = moved_from_[j * c.templates + t];
      }
    }
  }
  return true;
}

void StateSymmetries::Canonicalize(uint64_t* words, std::vector<int>* moved) const {
  // With `moved`: from_[x] is the fact of the input now at place x.
  std::vector<int>* from = nullptr;
  if (moved != nullptr) {
    for (size_t f = 0; f < moved->size(); ++f) (*moved)[f] = static_cast<int>(f);
    if (classes_.empty()) return;
    from_ = *moved;
    from = &from_;
  }
  // Sorting one class can unsort another that shares facts with it (the
  // sandwiches on the trays): a few rounds, each class in turn.
  for (int round = 0; round < 8; ++round) {
    bool changed = false;
    for (const Class& c : classes_) {
      changed |= c.sortable ? Sort(c, words, from) : Bubble(c, words, from);
    }
    if (!changed) break;
  }
  if (moved != nullptr) {
    for (size_t x = 0; x < from_.size(); ++x) (*moved)[from_[x]] = static_cast<int>(x);
  }
}

}  // namespace roar::planner
