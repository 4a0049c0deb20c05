// AffordanceService queries over the read model.
#include "read/affordance_queries.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "absl/container/flat_hash_map.h"
#include "absl/container/flat_hash_set.h"
#include "absl/container/inlined_vector.h"
#include "absl/strings/str_cat.h"
#include "roar/common/status.h"
#include "read/source_proto.h"
#include "read/validation.h"

namespace roar::server {
namespace {

// One cell as a query sees it: a fact, a prediction, or nothing.
struct CellView {
  v1::Provenance provenance = v1::PROVENANCE_UNKNOWN;
  double score = 0;
  double confidence = 0;
  const Belief* belief = nullptr;  // for facts
  // For a lexical inference: its cell and the object's sense.
  const LexicalCell* lexical = nullptr;
  const std::string* sense = nullptr;
};

// The view of a lexically inferred cell (nothing when the answer lacks it).
CellView LexicalView(const LexicalAnswer& a, ColumnId column) {
  CellView v;
  if (const LexicalCell* c = a.Find(column); c != nullptr) {
    v.provenance = v1::PROVENANCE_INFERRED;
    v.score = c->score;
    v.confidence = c->confidence;
    v.lexical = c;
    v.sense = &a.sense;
  }
  return v;
}

// Sets the model version of an inferred cell, or where a lexical one came from.
template <typename Message>
void FillInferred(const Snapshot& s, const CellView& v, Message* out) {
  if (v.provenance != v1::PROVENANCE_INFERRED) return;
  if (v.lexical == nullptr) {
    out->set_model_version(s.model_version);
    return;
  }
  for (const std::string& n : v.lexical->from) out->add_inferred_from(n);
  out->set_lexical_sense(*v.sense);
}

// The view of a known cell (unknown when the object has no fact there).
CellView KnownView(const ObjectEntry& e, ColumnId column) {
  CellView v;
  if (const Fact* f = e.FindFact(column); f != nullptr) {
    v.provenance = v1::PROVENANCE_KNOWN;
    v.score = f->belief.score;
    v.confidence = f->belief.confidence;
    v.belief = &f->belief;
  }
  return v;
}

CellView View(const Snapshot& s, const ObjectEntry& e, ColumnId column, bool include_inferred) {
  CellView v = KnownView(e, column);
  if (v.provenance == v1::PROVENANCE_KNOWN) return v;
  if (include_inferred && s.model_version != 0) {
    if (const Inferred* p = e.FindInferred(column); p != nullptr) {
      v.provenance = v1::PROVENANCE_INFERRED;
      v.score = p->score;
      v.confidence = p->confidence;
    }
  }
  return v;
}

void FillEvidence(const Belief& b, v1::EvidenceSummary* out) {
  out->set_observation_count(b.observation_count);
  out->set_total_weight(b.total_weight);
  for (int i = 0; i < kSourceCount; ++i) {
    if (b.per_source[i] == 0) continue;
    auto* sc = out->add_sources();
    sc->set_source(ToProto(static_cast<Source>(i)));
    sc->set_count(b.per_source[i]);
  }
  auto* ts = out->mutable_last_observed();
  ts->set_seconds(b.last_observed_us / 1000000);
  ts->set_nanos(static_cast<int32_t>((b.last_observed_us % 1000000) * 1000));
}

// Everything of an affordance but where an inferred one came from.
void FillCell(const ColumnTable& columns, ColumnId column, const CellView& v, v1::Affordance* a) {
  const auto& [action, role] = columns.columns[column];
  a->set_action(action);
  a->set_role(role);
  a->set_predicate(columns.predicate[column]);
  a->set_score(v.score);
  a->set_confidence(v.confidence);
  a->set_provenance(v.provenance);
  if (v.belief != nullptr) FillEvidence(*v.belief, a->mutable_evidence());
}

void FillAffordance(const Snapshot& s, ColumnId column, const CellView& v, v1::Affordance* a) {
  FillCell(*s.columns, column, v, a);
  FillInferred(s, v, a);
}

// The thresholds a query holds cells to: facts to `score`, predictions to
// `inferred_score` (README "Candidates"), both to `confidence`.
struct Thresholds {
  double score = 0;
  double inferred_score = 0;
  double confidence = 0;
};

bool Holds(const CellView& v, const Thresholds& t) {
  if (v.provenance == v1::PROVENANCE_UNKNOWN) return false;
  const double min = v.provenance == v1::PROVENANCE_INFERRED ? t.inferred_score : t.score;
  return v.score >= min && v.confidence >= t.confidence;
}

// What a cell lends a candidate's rank: score x confidence for a fact; for a
// prediction its probability times the evidence bound of its confidence
// (confidence = |2p - 1| x bound), which, unlike p x confidence, keeps growing
// with p below 0.5.
double Support(const CellView& v) {
  if (v.provenance != v1::PROVENANCE_INFERRED) return v.score * v.confidence;
  if (v.lexical != nullptr) return v.score * v.lexical->bound;
  const double margin = std::abs(2 * v.score - 1);
  const double bound = margin > 1e-9 ? std::min(1.0, v.confidence / margin) : 0.0;
  return v.score * bound;
}

absl::Status CheckThresholds(bool has_min_score, double min_score, double min_confidence) {
  if (has_min_score) ROAR_RETURN_IF_ERROR(CheckUnit("min_score", min_score));
  return CheckUnit("min_confidence", min_confidence);
}

// The thresholds of a FindObjects or FindSubstitutes request, checked.
template <typename Request>
absl::StatusOr<Thresholds> MatchThresholds(const Request& req) {
  ROAR_RETURN_IF_ERROR(CheckThresholds(req.has_min_score(), req.min_score(), req.min_confidence()));
  if (req.has_min_inferred_score()) {
    ROAR_RETURN_IF_ERROR(CheckUnit("min_inferred_score", req.min_inferred_score()));
  }
  Thresholds t;
  t.score = req.has_min_score() ? req.min_score() : kDefaultMinScore;
  t.inferred_score = req.has_min_inferred_score() ? req.min_inferred_score() : t.score;
  t.confidence = req.min_confidence();
  return t;
}

// Resolves predicate names to columns; unknown names are INVALID_ARGUMENT.
absl::StatusOr<std::vector<ColumnId>> ResolvePredicates(
    const Snapshot& s, const google::protobuf::RepeatedPtrField<std::string>& names,
    const std::string& field) {
  std::vector<ColumnId> cols;
  std::set<ColumnId> seen;
  for (int i = 0; i < names.size(); ++i) {
    auto f = [&] { return absl::StrCat(field, "[", i, "]"); };
    ROAR_RETURN_IF_ERROR(CheckLookupName(f, names[i]));
    int64_t c = s.columns->FindPredicate(names[i]);
    if (c < 0) {
      return absl::InvalidArgumentError(absl::StrCat(f(), ": unknown predicate '", names[i],
                                                     "' (roar predicates lists the defined ones)"));
    }
    if (seen.insert(static_cast<ColumnId>(c)).second) cols.push_back(static_cast<ColumnId>(c));
  }
  return cols;
}

// Fills `match` with `object` if it holds every required column (in order,
// with evidence), its cells as `view` shows them; false otherwise.
template <typename ViewOf>
bool MatchCells(const Snapshot& s, const std::string& object, const std::vector<ColumnId>& required,
                const Thresholds& t, ViewOf&& view, v1::ObjectMatch* match) {
  double log_rank = 0;
  for (ColumnId c : required) {
    CellView v = view(c);
    if (!Holds(v, t)) return false;
    auto* ev = match->add_evidence();
    const auto& [action, role] = s.columns->columns[c];
    ev->set_predicate(s.columns->predicate[c]);
    ev->set_action(action);
    ev->set_role(role);
    ev->set_score(v.score);
    ev->set_confidence(v.confidence);
    ev->set_provenance(v.provenance);
    if (v.belief != nullptr) FillEvidence(*v.belief, ev->mutable_evidence());
    FillInferred(s, v, ev);
    double p = Support(v);
    log_rank += p > 0 ? std::log(p) : -1e300;
  }
  match->set_object(object);
  match->set_rank(required.empty() ? 0 : std::exp(log_rank / static_cast<double>(required.size())));
  return true;
}

bool Match(const Snapshot& s, const ObjectEntry& e, const std::vector<ColumnId>& required,
           const Thresholds& t, bool include_inferred, v1::ObjectMatch* match) {
  return MatchCells(
      s, e.name, required, t, [&](ColumnId c) { return View(s, e, c, include_inferred); }, match);
}

// Sets has[k] for each required column (given as sorted (column, k) pairs)
// that the entry holds, by merging with its sorted fact (and prediction)
// columns. Facts win over predictions.
void HeldColumns(const Snapshot& s, const ObjectEntry& e,
                 const std::vector<std::pair<ColumnId, uint32_t>>& by_id, bool include_inferred,
                 const Thresholds& t, std::vector<char>* has) {
  std::fill(has->begin(), has->end(), 0);
  const auto& fc = e.fact_columns;
  const auto& ic = e.inferred_columns;
  bool predictions = include_inferred && s.model_version != 0;
  size_t f = 0, i = 0;
  for (const auto& [column, k] : by_id) {
    while (f < fc.size() && fc[f] < column) ++f;
    if (f < fc.size() && fc[f] == column) {
      const Belief& b = e.facts[f].belief;
      (*has)[k] = b.score >= t.score && b.confidence >= t.confidence;
      continue;
    }
    if (!predictions) continue;
    while (i < ic.size() && ic[i] < column) ++i;
    if (i < ic.size() && ic[i] == column) {
      const Inferred& p = e.inferred[i];
      (*has)[k] = p.score >= t.inferred_score && p.confidence >= t.confidence;
    }
  }
}

// How many of a match's required affordances are inferred, not known.
int InferredCount(const v1::ObjectMatch& m) {
  int n = 0;
  for (const auto& e : m.evidence()) n += e.provenance() == v1::PROVENANCE_INFERRED;
  return n;
}

// The ranking rule (README "Confidence"): candidates that hold every
// required affordance as a fact come first, then those that need fewer
// inferred ones; within each, the greater rank (the geometric mean of score
// × confidence), then the name. A robot acts on evidence before guesses.
void SortMatches(google::protobuf::RepeatedPtrField<v1::ObjectMatch>* matches, uint32_t limit) {
  // Sorts the element pointers in place (no message is copied).
  absl::flat_hash_map<const v1::ObjectMatch*, int> inferred;
  for (const auto& m : *matches) inferred[&m] = InferredCount(m);
  std::sort(matches->pointer_begin(), matches->pointer_end(),
            [&](const v1::ObjectMatch* a, const v1::ObjectMatch* b) {
              const int ia = inferred[a], ib = inferred[b];
              if (ia != ib) return ia < ib;
              if (a->rank() != b->rank()) return a->rank() > b->rank();
              return a->object() < b->object();
            });
  if (limit > 0 && static_cast<uint32_t>(matches->size()) > limit) {
    matches->DeleteSubrange(static_cast<int>(limit), matches->size() - static_cast<int>(limit));
  }
}

}  // namespace

void KnownAffordances(const ColumnTable& columns, const ObjectEntry& e,
                      google::protobuf::RepeatedPtrField<v1::Affordance>* out) {
  std::vector<ColumnId> cols;
  for (const Fact& f : e.facts) cols.push_back(f.column);
  std::sort(cols.begin(), cols.end(),
            [&](ColumnId a, ColumnId b) { return columns.columns[a] < columns.columns[b]; });
  for (ColumnId c : cols) FillCell(columns, c, KnownView(e, c), out->Add());
}

namespace {

// The body of a GetAffordances reply for one object.
void FillReply(const Snapshot& s, const ObjectEntry* e, const Thresholds& t, bool include_inferred,
               v1::GetAffordancesResponse* resp) {
  resp->set_object(e->name);
  auto by_name = [&](ColumnId a, ColumnId b) {
    return s.columns->columns[a] < s.columns->columns[b];
  };
  std::vector<ColumnId> known, inferred;
  for (const Fact& f : e->facts) known.push_back(f.column);
  if (include_inferred && s.model_version != 0) {
    for (const Inferred& p : e->inferred) {
      if (e->FindFact(p.column) == nullptr) inferred.push_back(p.column);
    }
  }
  std::sort(known.begin(), known.end(), by_name);
  std::sort(inferred.begin(), inferred.end(), by_name);
  for (const auto* list : {&known, &inferred}) {
    for (ColumnId c : *list) {
      CellView v = View(s, *e, c, include_inferred);
      if (!Holds(v, t)) continue;
      FillAffordance(s, c, v, resp->add_affordances());
    }
  }
}

}  // namespace

bool IsDefaultRequest(const v1::GetAffordancesRequest& req) {
  return !req.has_min_score() && req.min_confidence() == 0 &&
         (!req.has_include_inferred() || req.include_inferred());
}

std::shared_ptr<const std::string> DefaultReply(const Snapshot& s, const ObjectEntry& e) {
  if (auto cached = e.reply_cache.load(std::memory_order_acquire)) return cached;
  v1::GetAffordancesResponse resp;
  FillReply(s, &e, Thresholds{0, kDefaultMinScore, 0}, true, &resp);
  auto bytes = std::make_shared<std::string>();
  resp.SerializeToString(bytes.get());
  // Two first queries may both build it; either result is the same.
  e.reply_cache.store(bytes, std::memory_order_release);
  return bytes;
}

void AppendRevision(uint64_t revision, std::string* out) {
  if (revision == 0) return;                        // proto3 leaves default values out
  out->push_back(static_cast<char>((3 << 3) | 0));  // field 3, varint
  while (revision >= 0x80) {
    out->push_back(static_cast<char>((revision & 0x7f) | 0x80));
    revision >>= 7;
  }
  out->push_back(static_cast<char>(revision));
}

absl::Status GetAffordances(const Snapshot& s, const v1::GetAffordancesRequest& req,
                            v1::GetAffordancesResponse* resp, const LexicalInference* lexical) {
  ROAR_RETURN_IF_ERROR(CheckLookupName("object", req.object()));
  ROAR_RETURN_IF_ERROR(CheckThresholds(true, req.min_score(), req.min_confidence()));
  // Absent min_score: every fact, and the predictions likely to hold.
  const Thresholds t{req.min_score(), req.has_min_score() ? req.min_score() : kDefaultMinScore,
                     req.min_confidence()};
  const ObjectEntry* e = s.Find(req.object());
  bool include_inferred = !req.has_include_inferred() || req.include_inferred();
  if (e == nullptr) {
    if (lexical == nullptr || !include_inferred) {
      return absl::NotFoundError(absl::StrCat("object '", req.object(), "' is not known to ROAR"));
    }
    ROAR_ASSIGN_OR_RETURN(auto answer, lexical->Infer(s, req.object(), req.category(), true));
    resp->set_object(req.object());
    std::vector<ColumnId> cols;
    for (const LexicalCell& c : answer->cells) cols.push_back(c.column);
    std::sort(cols.begin(), cols.end(), [&](ColumnId a, ColumnId b) {
      return s.columns->columns[a] < s.columns->columns[b];
    });
    for (ColumnId c : cols) {
      CellView v = LexicalView(*answer, c);
      if (Holds(v, t)) FillAffordance(s, c, v, resp->add_affordances());
    }
    resp->set_revision(s.revision);
    return absl::OkStatus();
  }
  FillReply(s, e, t, include_inferred, resp);
  resp->set_revision(s.revision);
  return absl::OkStatus();
}

absl::Status FindObjects(const Snapshot& s, const v1::FindObjectsRequest& req,
                         const QueryLimits& limits, v1::FindObjectsResponse* resp) {
  if (req.predicates().empty()) {
    return absl::InvalidArgumentError("predicates: name at least one predicate");
  }
  ROAR_RETURN_IF_ERROR(CheckBatch("predicates", req.predicates().size(), limits.max_batch));
  ROAR_RETURN_IF_ERROR(CheckBatch("among", req.among().size(), limits.max_batch));
  ROAR_ASSIGN_OR_RETURN(const Thresholds t, MatchThresholds(req));
  bool include_inferred = !req.has_include_inferred() || req.include_inferred();
  ROAR_ASSIGN_OR_RETURN(std::vector<ColumnId> required,
                        ResolvePredicates(s, req.predicates(), "predicates"));
  resp->set_revision(s.revision);
  std::vector<const ObjectEntry*> candidates;
  if (!req.among().empty()) {
    std::set<std::string> seen;
    for (int i = 0; i < req.among().size(); ++i) {
      const std::string& name = req.among(i);
      ROAR_RETURN_IF_ERROR(CheckLookupName([&] { return absl::StrCat("among[", i, "]"); }, name));
      if (!seen.insert(name).second) continue;
      if (const ObjectEntry* e = s.Find(name); e != nullptr) {
        candidates.push_back(e);
      } else {
        resp->add_unknown_objects(name);
      }
    }
  } else {
    // Only objects with something in the rarest required column can qualify.
    ColumnId rarest = required.front();
    for (ColumnId c : required) {
      if (s.PostedCount(c) == 0) return absl::OkStatus();  // nobody has anything in it
      if (s.PostedCount(c) < s.PostedCount(rarest)) rarest = c;
    }
    candidates.reserve(s.PostedCount(rarest));
    s.ForEachPosted(rarest, [&](const ObjectEntry* e) { candidates.push_back(e); });
  }
  for (const ObjectEntry* e : candidates) {
    v1::ObjectMatch match;
    if (Match(s, *e, required, t, include_inferred, &match)) {
      *resp->add_matches() = std::move(match);
    }
  }
  SortMatches(resp->mutable_matches(), req.limit());
  return absl::OkStatus();
}

absl::Status FindSubstitutes(const Snapshot& s, const v1::FindSubstitutesRequest& req,
                             const QueryLimits& limits, v1::FindSubstitutesResponse* resp,
                             const LexicalInference* lexical) {
  ROAR_RETURN_IF_ERROR(CheckLookupName("missing_object", req.missing_object()));
  ROAR_RETURN_IF_ERROR(CheckBatch("scene_objects", req.scene_objects().size(), limits.max_batch));
  ROAR_RETURN_IF_ERROR(
      CheckBatch("required_predicates", req.required_predicates().size(), limits.max_batch));
  ROAR_ASSIGN_OR_RETURN(const Thresholds t, MatchThresholds(req));
  const double min_score = t.score;
  bool include_inferred = !req.has_include_inferred() || req.include_inferred();
  resp->set_missing_object(req.missing_object());
  resp->set_revision(s.revision);

  std::vector<ColumnId> required;
  if (!req.required_predicates().empty()) {
    ROAR_ASSIGN_OR_RETURN(required,
                          ResolvePredicates(s, req.required_predicates(), "required_predicates"));
  } else {
    const ObjectEntry* missing = s.Find(req.missing_object());
    if (missing == nullptr) {
      if (lexical == nullptr || !include_inferred) {
        return absl::NotFoundError(
            absl::StrCat("object '", req.missing_object(),
                         "' is not known to ROAR; name the required predicates instead"));
      }
      // Never observed: the predicates the lexicon infers it holds, from the
      // known objects nearest to it.
      std::string category = req.missing_category();
      if (category.empty()) {
        auto it = req.scene_categories().find(req.missing_object());
        if (it != req.scene_categories().end()) category = it->second;
      }
      auto answer = lexical->Infer(s, req.missing_object(), category, true);
      if (!answer.ok()) {
        return absl::NotFoundError(absl::StrCat("object '", req.missing_object(),
                                                "' is not known to ROAR and ",
                                                answer.status().message(),
                                                "; name the required predicates instead"));
      }
      // Held as a fact would be (score >= min_score, not min_inferred_score:
      // a low threshold for candidates must not widen what is required).
      for (const LexicalCell& c : (*answer)->cells) {
        if (!s.columns->predicate[c.column].empty() && c.score >= min_score &&
            c.confidence >= req.min_confidence()) {
          required.push_back(c.column);
        }
      }
      for (const auto& [name, similarity] : (*answer)->neighbours) {
        resp->add_required_inferred_from(name);
      }
    } else {
      // Every predicate the missing object holds, from known facts only.
      for (const Fact& f : missing->facts) {
        if (!s.columns->predicate[f.column].empty() && f.belief.score >= min_score &&
            f.belief.confidence >= req.min_confidence()) {
          required.push_back(f.column);
        }
      }
    }
    std::sort(required.begin(), required.end(), [&](ColumnId a, ColumnId b) {
      return s.columns->predicate[a] < s.columns->predicate[b];
    });
    if (required.empty()) {
      return absl::FailedPreconditionError(
          absl::StrCat("no predicate is known for '", req.missing_object(),
                       "' (score >= ", min_score, "); name the required predicates"));
    }
  }
  for (ColumnId c : required) resp->add_required_predicates(s.columns->predicate[c]);

  std::vector<char> held(required.size(), 0);
  absl::flat_hash_set<const ObjectEntry*> seen;
  absl::flat_hash_set<std::string> unknown;
  std::vector<uint32_t> missing;
  // The required columns in id order, to merge with each candidate's sorted
  // columns instead of searching them one by one.
  std::vector<std::pair<ColumnId, uint32_t>> by_id;
  for (uint32_t k = 0; k < required.size(); ++k) by_id.emplace_back(required[k], k);
  std::sort(by_id.begin(), by_id.end());
  std::vector<char> has(required.size());
  // Records a candidate's verdict: a rejection naming what it lacks, or
  // (when it lacks nothing) nothing; true when it qualifies.
  auto judge = [&](const std::string& name) {
    missing.clear();
    for (uint32_t k = 0; k < required.size(); ++k) {
      if (has[k]) {
        held[k] = 1;
      } else {
        missing.push_back(k);
      }
    }
    if (missing.empty()) return true;
    auto* rej = resp->add_rejected();
    rej->set_object(name);
    rej->mutable_missing()->Add(missing.begin(), missing.end());
    return false;
  };
  // The scene's objects lie anywhere in the snapshot: they are looked up in
  // stages, each prefetching what the next one reads (hash slot, entry, facts),
  // so that their cache misses overlap instead of queueing one after another.
  const int n = req.scene_objects().size();
  for (int i = 0; i < n; ++i) {
    const std::string& name = req.scene_objects(i);
    ROAR_RETURN_IF_ERROR(CheckLookupName([&] { return absl::StrCat("scene_objects[", i, "]"); }, name));
    s.Prefetch(name);
  }
  absl::InlinedVector<const ObjectEntry*, 64> entries(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const ObjectEntry* e = s.Find(req.scene_objects(i));
    entries[static_cast<size_t>(i)] = e;
    if (e == nullptr) continue;
    const char* p = reinterpret_cast<const char*>(e);
    for (size_t line = 0; line < sizeof(ObjectEntry); line += 64) __builtin_prefetch(p + line);
  }
  for (const ObjectEntry* e : entries) {
    if (e != nullptr && !e->facts.empty()) __builtin_prefetch(e->facts.data());
  }
  for (int i = 0; i < n; ++i) {
    const std::string& name = req.scene_objects(i);
    if (name == req.missing_object()) continue;
    const ObjectEntry* e = entries[static_cast<size_t>(i)];
    if (e == nullptr) {
      if (!unknown.insert(name).second) continue;
      // Never observed: a candidate by lexical inference, else unknown.
      absl::StatusOr<std::shared_ptr<const LexicalAnswer>> answer =
          absl::NotFoundError("no lexicon");
      if (lexical != nullptr && include_inferred) {
        auto category = req.scene_categories().find(name);
        answer = lexical->Infer(
            s, name, category == req.scene_categories().end() ? "" : category->second, true);
      }
      if (!answer.ok()) {
        resp->add_unknown_scene_objects(name);
        continue;
      }
      auto view = [&](ColumnId c) { return LexicalView(**answer, c); };
      for (uint32_t k = 0; k < required.size(); ++k) has[k] = Holds(view(required[k]), t);
      if (!judge(name)) continue;
      v1::ObjectMatch match;
      MatchCells(s, name, required, t, view, &match);
      *resp->add_substitutes() = std::move(match);
      continue;
    }
    if (!seen.insert(e).second) continue;
    // Which required predicates the candidate lacks (indices into required).
    HeldColumns(s, *e, by_id, include_inferred, t, &has);
    if (!judge(name)) continue;
    v1::ObjectMatch match;
    Match(s, *e, required, t, include_inferred, &match);
    *resp->add_substitutes() = std::move(match);
  }
  for (size_t k = 0; k < required.size(); ++k) {
    if (!held[k]) resp->add_unmet_predicates(s.columns->predicate[required[k]]);
  }
  SortMatches(resp->mutable_substitutes(), req.limit());
  return absl::OkStatus();
}

absl::Status ScoreRelations(const Snapshot& s, const v1::ScoreRelationsRequest& req,
                            const QueryLimits& limits, v1::ScoreRelationsResponse* resp,
                            const LexicalInference* lexical) {
  ROAR_RETURN_IF_ERROR(CheckBatch("cells", req.cells().size(), limits.max_batch));
  bool include_inferred = !req.has_include_inferred() || req.include_inferred();
  // The lexical answers for the objects of the batch that are not in the
  // snapshot (nullptr: none), one inference per object.
  absl::flat_hash_map<std::string, std::shared_ptr<const LexicalAnswer>> answers;
  auto answer_for = [&](const std::string& object) -> const LexicalAnswer* {
    if (lexical == nullptr || !include_inferred) return nullptr;
    auto [it, fresh] = answers.try_emplace(object);
    if (fresh) {
      auto category = req.categories().find(object);
      auto a = lexical->Infer(s, object, category == req.categories().end() ? "" : category->second,
                              true);
      if (a.ok()) it->second = *std::move(a);
    }
    return it->second.get();
  };
  resp->set_revision(s.revision);
  for (int i = 0; i < req.cells().size(); ++i) {
    const v1::Cell& cell = req.cells(i);
    auto f = [i](const char* part) { return absl::StrCat("cells[", i, "].", part); };
    ROAR_RETURN_IF_ERROR(CheckLookupName([&] { return f("object"); }, cell.object()));
    ROAR_RETURN_IF_ERROR(CheckLookupName([&] { return f("action"); }, cell.action()));
    ROAR_RETURN_IF_ERROR(CheckLookupName([&] { return f("role"); }, cell.role()));
    auto* out = resp->add_scores();
    *out->mutable_cell() = cell;
    out->set_provenance(v1::PROVENANCE_UNKNOWN);
    int64_t c = s.columns->Find(cell.action(), cell.role());
    if (c < 0) continue;
    auto column = static_cast<ColumnId>(c);
    out->set_predicate(s.columns->predicate[column]);
    const ObjectEntry* e = s.Find(cell.object());
    CellView v;
    if (e != nullptr) {
      v = View(s, *e, column, include_inferred);
    } else if (const LexicalAnswer* a = answer_for(cell.object()); a != nullptr) {
      v = LexicalView(*a, column);
    }
    out->set_provenance(v.provenance);
    out->set_score(v.score);
    out->set_confidence(v.confidence);
    if (v.belief != nullptr) FillEvidence(*v.belief, out->mutable_evidence());
    FillInferred(s, v, out);
  }
  return absl::OkStatus();
}

}  // namespace roar::server
