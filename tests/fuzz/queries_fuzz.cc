// libFuzzer target: request validation and the read-path queries. The first
// byte picks the RPC, the rest is its request in protobuf wire format, run
// against a small snapshot as the server would.
#include <cstddef>
#include <cstdint>
#include <memory>

#include "read/affordance_queries.h"
#include "read/read_model.h"

namespace {

std::shared_ptr<const roar::server::Snapshot> MakeSnapshot() {
  using roar::server::CellFact;
  roar::server::SnapshotBuilder b(std::make_shared<const roar::server::Snapshot>());
  auto fact = [](const char* action, const char* role, double score) {
    CellFact f;
    f.action = action;
    f.role = role;
    f.belief.score = score;
    f.belief.confidence = 0.75;
    f.belief.total_weight = 2;
    f.belief.observation_count = 2;
    f.belief.per_source[1] = 2;
    return f;
  };
  b.SetFacts("spoon", {fact("stir", "with", 1), fact("pick", "null", 1)});
  b.SetFacts("knife", {fact("cut", "with", 1), fact("stir", "with", 0.7), fact("pick", "null", 1)});
  b.SetFacts("bowl", {fact("stir", "in", 1), fact("pick", "null", 0.2)});
  b.AddObject("table");
  b.SetPredicates({{"stir", "with", "stirWith"}, {"cut", "with", "cutWith"},
                   {"pick", "null", "pickable"}, {"stir", "in", "stirIn"}});
  b.SetModel(3, {{"bowl", "cut", "with", 0.1, 0.4}, {"spoon", "cut", "with", 0.3, 0.6}});
  return b.Build(7);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const auto snapshot = MakeSnapshot();
  static const roar::server::QueryLimits limits{.max_batch = 64};
  if (size == 0) return 0;
  const char* bytes = reinterpret_cast<const char*>(data + 1);
  int n = static_cast<int>(size - 1);
  namespace v1 = roar::v1;
  switch (data[0] % 4) {
    case 0: {
      v1::GetAffordancesRequest req;
      if (!req.ParseFromArray(bytes, n)) return 0;
      v1::GetAffordancesResponse resp;
      (void)roar::server::GetAffordances(*snapshot, req, &resp);
      break;
    }
    case 1: {
      v1::FindObjectsRequest req;
      if (!req.ParseFromArray(bytes, n)) return 0;
      v1::FindObjectsResponse resp;
      (void)roar::server::FindObjects(*snapshot, req, limits, &resp);
      break;
    }
    case 2: {
      v1::FindSubstitutesRequest req;
      if (!req.ParseFromArray(bytes, n)) return 0;
      v1::FindSubstitutesResponse resp;
      (void)roar::server::FindSubstitutes(*snapshot, req, limits, &resp);
      break;
    }
    default: {
      v1::ScoreRelationsRequest req;
      if (!req.ParseFromArray(bytes, n)) return 0;
      v1::ScoreRelationsResponse resp;
      (void)roar::server::ScoreRelations(*snapshot, req, limits, &resp);
      break;
    }
  }
  return 0;
}
