// AffordanceService queries over the read model.
#include "affordance_queries.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "absl/strings/str_cat.h"
#include "roar/common/status.h"
#include "validation.h"

namespace roar::server {
namespace {

// One cell as a query sees it: a fact, a prediction, or nothing.
struct CellView {
  v1::Provenance provenance = v1::PROVENANCE_UNKNOWN;
  double score = 0;
  double confidence = 0;
  const Belief* belief = nullptr;  // for facts
};

CellView View(const Snapshot& s, const ObjectEntry& e, ColumnId column, bool include_inferred) {
  CellView v;
  if (const Fact* f = e.FindFact(column); f != nullptr) {
    v.provenance = v1::PROVENANCE_KNOWN;
    v.score = f->belief.score;
    v.confidence = f->belief.confidence;
    v.belief = &f->belief;
  } else if (include_inferred && s.model_version != 0) {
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

void FillAffordance(const Snapshot& s, ColumnId column, const CellView& v, v1::Affordance* a) {
  const auto& [action, role] = s.columns->columns[column];
  a->set_action(action);
  a->set_role(role);
  a->set_predicate(s.columns->predicate[column]);
  a->set_score(v.score);
  a->set_confidence(v.confidence);
  a->set_provenance(v.provenance);
  if (v.belief != nullptr) FillEvidence(*v.belief, a->mutable_evidence());
  if (v.provenance == v1::PROVENANCE_INFERRED) a->set_model_version(s.model_version);
}

bool Holds(const CellView& v, double min_score, double min_confidence) {
  return v.provenance != v1::PROVENANCE_UNKNOWN && v.score >= min_score &&
         v.confidence >= min_confidence;
}

absl::Status CheckThresholds(bool has_min_score, double min_score, double min_confidence) {
  if (has_min_score) ROAR_RETURN_IF_ERROR(CheckUnit("min_score", min_score));
  return CheckUnit("min_confidence", min_confidence);
}

// Resolves predicate names to columns; unknown names are INVALID_ARGUMENT.
absl::StatusOr<std::vector<ColumnId>> ResolvePredicates(
    const Snapshot& s, const google::protobuf::RepeatedPtrField<std::string>& names,
    const std::string& field) {
  std::vector<ColumnId> cols;
  std::set<ColumnId> seen;
  for (int i = 0; i < names.size(); ++i) {
    std::string f = absl::StrCat(field, "[", i, "]");
    ROAR_RETURN_IF_ERROR(CheckName(f, names[i]));
    int64_t c = s.columns->FindPredicate(names[i]);
    if (c < 0) {
      return absl::InvalidArgumentError(absl::StrCat(
          f, ": unknown predicate '", names[i], "' (roar predicates lists the defined ones)"));
    }
    if (seen.insert(static_cast<ColumnId>(c)).second) cols.push_back(static_cast<ColumnId>(c));
  }
  return cols;
}

// Evaluates a candidate against the required columns: fills a match if every
// one is held, else the names of those that are not.
bool Match(const Snapshot& s, const ObjectEntry& e, const std::vector<ColumnId>& required,
           double min_score, double min_confidence, bool include_inferred, v1::ObjectMatch* match,
           std::vector<ColumnId>* missing) {
  double log_rank = 0;
  bool all = true;
  for (ColumnId c : required) {
    CellView v = View(s, e, c, include_inferred);
    if (!Holds(v, min_score, min_confidence)) {
      all = false;
      if (missing != nullptr) missing->push_back(c);
      if (missing == nullptr) return false;
      continue;
    }
    if (!all) continue;
    auto* ev = match->add_evidence();
    const auto& [action, role] = s.columns->columns[c];
    ev->set_predicate(s.columns->predicate[c]);
    ev->set_action(action);
    ev->set_role(role);
    ev->set_score(v.score);
    ev->set_confidence(v.confidence);
    ev->set_provenance(v.provenance);
    if (v.belief != nullptr) FillEvidence(*v.belief, ev->mutable_evidence());
    if (v.provenance == v1::PROVENANCE_INFERRED) ev->set_model_version(s.model_version);
    double p = v.score * v.confidence;
    log_rank += p > 0 ? std::log(p) : -1e300;
  }
  if (!all) return false;
  match->set_object(e.name);
  match->set_rank(required.empty() ? 0 : std::exp(log_rank / static_cast<double>(required.size())));
  return true;
}

void SortMatches(google::protobuf::RepeatedPtrField<v1::ObjectMatch>* matches, uint32_t limit) {
  std::sort(matches->begin(), matches->end(), [](const v1::ObjectMatch& a, const v1::ObjectMatch& b) {
    if (a.rank() != b.rank()) return a.rank() > b.rank();
    return a.object() < b.object();
  });
  if (limit > 0 && static_cast<uint32_t>(matches->size()) > limit) {
    matches->DeleteSubrange(static_cast<int>(limit), matches->size() - static_cast<int>(limit));
  }
}

}  // namespace

v1::Source ToProto(Source source) {
  switch (source) {
    case Source::kManual: return v1::SOURCE_MANUAL;
    case Source::kDomain: return v1::SOURCE_DOMAIN;
    case Source::kText: return v1::SOURCE_TEXT;
    case Source::kExecution: return v1::SOURCE_EXECUTION;
    case Source::kImport: return v1::SOURCE_IMPORT;
  }
  return v1::SOURCE_UNSPECIFIED;
}

bool FromProto(v1::Source source, Source* out) {
  switch (source) {
    case v1::SOURCE_MANUAL: *out = Source::kManual; return true;
    case v1::SOURCE_DOMAIN: *out = Source::kDomain; return true;
    case v1::SOURCE_TEXT: *out = Source::kText; return true;
    case v1::SOURCE_EXECUTION: *out = Source::kExecution; return true;
    case v1::SOURCE_IMPORT: *out = Source::kImport; return true;
    default: return false;
  }
}

void KnownAffordances(const Snapshot& s, const ObjectEntry& e,
                      google::protobuf::RepeatedPtrField<v1::Affordance>* out) {
  std::vector<ColumnId> cols;
  for (const Fact& f : e.facts) cols.push_back(f.column);
  std::sort(cols.begin(), cols.end(), [&](ColumnId a, ColumnId b) {
    return s.columns->columns[a] < s.columns->columns[b];
  });
  for (ColumnId c : cols) FillAffordance(s, c, View(s, e, c, false), out->Add());
}

absl::Status GetAffordances(const Snapshot& s, const v1::GetAffordancesRequest& req,
                            v1::GetAffordancesResponse* resp) {
  ROAR_RETURN_IF_ERROR(CheckName("object", req.object()));
  ROAR_RETURN_IF_ERROR(CheckThresholds(true, req.min_score(), req.min_confidence()));
  const ObjectEntry* e = s.Find(req.object());
  if (e == nullptr) {
    return absl::NotFoundError(absl::StrCat("object '", req.object(), "' is not known to ROAR"));
  }
  bool include_inferred = !req.has_include_inferred() || req.include_inferred();
  resp->set_object(e->name);
  resp->set_revision(s.revision);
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
      if (v.score < req.min_score() || v.confidence < req.min_confidence()) continue;
      FillAffordance(s, c, v, resp->add_affordances());
    }
  }
  return absl::OkStatus();
}

absl::Status FindObjects(const Snapshot& s, const v1::FindObjectsRequest& req,
                         const QueryLimits& limits, v1::FindObjectsResponse* resp) {
  if (req.predicates().empty()) {
    return absl::InvalidArgumentError("predicates: name at least one predicate");
  }
  ROAR_RETURN_IF_ERROR(CheckBatch("predicates", req.predicates().size(), limits.max_batch));
  ROAR_RETURN_IF_ERROR(CheckBatch("among", req.among().size(), limits.max_batch));
  ROAR_RETURN_IF_ERROR(CheckThresholds(req.has_min_score(), req.min_score(), req.min_confidence()));
  double min_score = req.has_min_score() ? req.min_score() : kDefaultMinScore;
  bool include_inferred = !req.has_include_inferred() || req.include_inferred();
  ROAR_ASSIGN_OR_RETURN(std::vector<ColumnId> required,
                        ResolvePredicates(s, req.predicates(), "predicates"));
  resp->set_revision(s.revision);
  std::vector<const ObjectEntry*> candidates;
  if (!req.among().empty()) {
    std::set<std::string> seen;
    for (int i = 0; i < req.among().size(); ++i) {
      const std::string& name = req.among(i);
      ROAR_RETURN_IF_ERROR(CheckName(absl::StrCat("among[", i, "]"), name));
      if (!seen.insert(name).second) continue;
      if (const ObjectEntry* e = s.Find(name); e != nullptr) {
        candidates.push_back(e);
      } else {
        resp->add_unknown_objects(name);
      }
    }
  } else {
    // Only objects with something in the rarest required column can qualify.
    const std::vector<const ObjectEntry*>* rarest = nullptr;
    for (ColumnId c : required) {
      const auto& p = c < s.postings.size() ? s.postings[c] : nullptr;
      if (!p) return absl::OkStatus();  // nobody has anything in this column
      if (rarest == nullptr || p->size() < rarest->size()) rarest = p.get();
    }
    candidates = *rarest;
  }
  for (const ObjectEntry* e : candidates) {
    v1::ObjectMatch match;
    if (Match(s, *e, required, min_score, req.min_confidence(), include_inferred, &match, nullptr)) {
      *resp->add_matches() = std::move(match);
    }
  }
  SortMatches(resp->mutable_matches(), req.limit());
  return absl::OkStatus();
}

absl::Status FindSubstitutes(const Snapshot& s, const v1::FindSubstitutesRequest& req,
                             const QueryLimits& limits, v1::FindSubstitutesResponse* resp) {
  ROAR_RETURN_IF_ERROR(CheckName("missing_object", req.missing_object()));
  ROAR_RETURN_IF_ERROR(CheckBatch("scene_objects", req.scene_objects().size(), limits.max_batch));
  ROAR_RETURN_IF_ERROR(
      CheckBatch("required_predicates", req.required_predicates().size(), limits.max_batch));
  ROAR_RETURN_IF_ERROR(CheckThresholds(req.has_min_score(), req.min_score(), req.min_confidence()));
  double min_score = req.has_min_score() ? req.min_score() : kDefaultMinScore;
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
      return absl::NotFoundError(absl::StrCat(
          "object '", req.missing_object(),
          "' is not known to ROAR; name the required predicates instead"));
    }
    // Every predicate the missing object holds, from known facts only.
    for (const Fact& f : missing->facts) {
      if (!s.columns->predicate[f.column].empty() && f.belief.score >= min_score &&
          f.belief.confidence >= req.min_confidence()) {
        required.push_back(f.column);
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
  std::set<std::string> seen;
  for (int i = 0; i < req.scene_objects().size(); ++i) {
    const std::string& name = req.scene_objects(i);
    ROAR_RETURN_IF_ERROR(CheckName(absl::StrCat("scene_objects[", i, "]"), name));
    if (name == req.missing_object() || !seen.insert(name).second) continue;
    const ObjectEntry* e = s.Find(name);
    if (e == nullptr) {
      resp->add_unknown_scene_objects(name);
      continue;
    }
    v1::ObjectMatch match;
    std::vector<ColumnId> missing;
    if (Match(s, *e, required, min_score, req.min_confidence(), include_inferred, &match, &missing)) {
      std::fill(held.begin(), held.end(), 1);
      *resp->add_substitutes() = std::move(match);
      continue;
    }
    auto* rej = resp->add_rejected();
    rej->set_object(name);
    for (ColumnId c : missing) rej->add_missing_predicates(s.columns->predicate[c]);
    for (size_t k = 0; k < required.size(); ++k) {
      if (std::find(missing.begin(), missing.end(), required[k]) == missing.end()) held[k] = 1;
    }
  }
  for (size_t k = 0; k < required.size(); ++k) {
    if (!held[k]) resp->add_unmet_predicates(s.columns->predicate[required[k]]);
  }
  SortMatches(resp->mutable_substitutes(), req.limit());
  return absl::OkStatus();
}

absl::Status ScoreRelations(const Snapshot& s, const v1::ScoreRelationsRequest& req,
                            const QueryLimits& limits, v1::ScoreRelationsResponse* resp) {
  ROAR_RETURN_IF_ERROR(CheckBatch("cells", req.cells().size(), limits.max_batch));
  bool include_inferred = !req.has_include_inferred() || req.include_inferred();
  resp->set_revision(s.revision);
  for (int i = 0; i < req.cells().size(); ++i) {
    const v1::Cell& cell = req.cells(i);
    std::string f = absl::StrCat("cells[", i, "]");
    ROAR_RETURN_IF_ERROR(CheckName(f + ".object", cell.object()));
    ROAR_RETURN_IF_ERROR(CheckName(f + ".action", cell.action()));
    ROAR_RETURN_IF_ERROR(CheckName(f + ".role", cell.role()));
    auto* out = resp->add_scores();
    *out->mutable_cell() = cell;
    out->set_provenance(v1::PROVENANCE_UNKNOWN);
    int64_t c = s.columns->Find(cell.action(), cell.role());
    if (c < 0) continue;
    auto column = static_cast<ColumnId>(c);
    out->set_predicate(s.columns->predicate[column]);
    const ObjectEntry* e = s.Find(cell.object());
    if (e == nullptr) continue;
    CellView v = View(s, *e, column, include_inferred);
    out->set_provenance(v.provenance);
    out->set_score(v.score);
    out->set_confidence(v.confidence);
    if (v.belief != nullptr) FillEvidence(*v.belief, out->mutable_evidence());
    if (v.provenance == v1::PROVENANCE_INFERRED) out->set_model_version(s.model_version);
  }
  return absl::OkStatus();
}

}  // namespace roar::server
