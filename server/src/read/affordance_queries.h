// The read queries of AffordanceService, answered from one snapshot of the
// read model (no database access).
#pragma once

#include "absl/status/status.h"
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

// Every affordance of one object; NOT_FOUND if unknown.
absl::Status GetAffordances(const Snapshot& snapshot, const v1::GetAffordancesRequest& request,
                            v1::GetAffordancesResponse* response);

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
// Alg. 1), ranked as FindObjects ranks.
absl::Status FindSubstitutes(const Snapshot& snapshot, const v1::FindSubstitutesRequest& request,
                             const QueryLimits& limits, v1::FindSubstitutesResponse* response);

// Score, confidence and provenance of each requested cell.
absl::Status ScoreRelations(const Snapshot& snapshot, const v1::ScoreRelationsRequest& request,
                            const QueryLimits& limits, v1::ScoreRelationsResponse* response);

// Fills `out` with an object's known affordances (for change notifications).
void KnownAffordances(const Snapshot& snapshot, const ObjectEntry& entry,
                      google::protobuf::RepeatedPtrField<v1::Affordance>* out);

}  // namespace roar::server
