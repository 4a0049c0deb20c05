// The read queries of AffordanceService, answered from one snapshot of the
// read model (no database access).
#pragma once

#include "absl/status/status.h"
#include "read/lexical_inference.h"
#include "read/read_model.h"
#include "roar/v1/affordance.pb.h"

namespace roar::server {

// Limits of the read queries.
struct QueryLimits {
  // Most cells of a ScoreRelations batch, scene objects of FindSubstitutes,
  // candidates of FindObjects.
  size_t max_batch = 10000;
};

// The default score threshold of FindObjects and FindSubstitutes.
inline constexpr double kDefaultMinScore = 0.5;

// Every affordance of one object. An object not in the snapshot is inferred
// by `lexical` when given (and the request includes inferred affordances);
// NOT_FOUND if it is unknown and cannot be inferred.
absl::Status GetAffordances(const Snapshot& snapshot, const v1::GetAffordancesRequest& request,
                            v1::GetAffordancesResponse* response,
                            const LexicalInference* lexical = nullptr);

// Whether a GetAffordances request asks for the default reply (no
// thresholds, inferred included), which is cached per object.
bool IsDefaultRequest(const v1::GetAffordancesRequest& request);

// The serialised default GetAffordances reply of an object without its
// revision field (append it with AppendRevision); cached in the entry.
std::shared_ptr<const std::string> DefaultReply(const Snapshot& snapshot, const ObjectEntry& entry);

// Appends GetAffordancesResponse.revision in wire format.
void AppendRevision(uint64_t revision, std::string* out);

// Objects holding every requested predicate, ranked by the geometric mean of
// score x confidence over the predicates.
absl::Status FindObjects(const Snapshot& snapshot, const v1::FindObjectsRequest& request,
                         const QueryLimits& limits, v1::FindObjectsResponse* response);

// Scene objects that hold every predicate the missing object needs (paper,
// Alg. 1), ranked as FindObjects ranks. Scene objects not in the snapshot
// qualify by `lexical` inference when given, as inferred candidates.
absl::Status FindSubstitutes(const Snapshot& snapshot, const v1::FindSubstitutesRequest& request,
                             const QueryLimits& limits, v1::FindSubstitutesResponse* response,
                             const LexicalInference* lexical = nullptr);

// Score, confidence and provenance of each requested cell; the cells of
// objects not in the snapshot are inferred by `lexical` when given.
absl::Status ScoreRelations(const Snapshot& snapshot, const v1::ScoreRelationsRequest& request,
                            const QueryLimits& limits, v1::ScoreRelationsResponse* response,
                            const LexicalInference* lexical = nullptr);

// Fills `out` with an object's known affordances (for change notifications),
// from the entry and the column table of the snapshot that holds it.
void KnownAffordances(const ColumnTable& columns, const ObjectEntry& entry,
                      google::protobuf::RepeatedPtrField<v1::Affordance>* out);

}  // namespace roar::server
