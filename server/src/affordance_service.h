// AffordanceService (roar.v1): reads from the read model, and the watch stream.
#pragma once

#include <memory>

#include "affordance_queries.h"
#include "arena_allocator.h"
#include "auth.h"
#include "change_log.h"
#include "read_model.h"
#include "roar/v1/affordance.grpc.pb.h"

namespace roar::server {

// GetAffordances is a raw method: its default reply is served from bytes
// serialised once per object, so that it adds next to nothing to gRPC's cost.
using AffordanceServiceBase = v1::AffordanceService::WithRawCallbackMethod_GetAffordances<
    v1::AffordanceService::CallbackService>;

class AffordanceServiceImpl final : public AffordanceServiceBase {
 public:
  AffordanceServiceImpl(const SnapshotHolder* holder, ChangeLog* log, QueryLimits limits,
                        const Authorizer* auth);
  ~AffordanceServiceImpl() override;

  grpc::ServerUnaryReactor* GetAffordances(grpc::CallbackServerContext* context,
                                           const grpc::ByteBuffer* request,
                                           grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* FindObjects(grpc::CallbackServerContext* context,
                                        const v1::FindObjectsRequest* request,
                                        v1::FindObjectsResponse* response) override;
  grpc::ServerUnaryReactor* FindSubstitutes(grpc::CallbackServerContext* context,
                                            const v1::FindSubstitutesRequest* request,
                                            v1::FindSubstitutesResponse* response) override;
  grpc::ServerUnaryReactor* ScoreRelations(grpc::CallbackServerContext* context,
                                           const v1::ScoreRelationsRequest* request,
                                           v1::ScoreRelationsResponse* response) override;
  grpc::ServerWriteReactor<v1::AffordanceChange>* WatchAffordances(
      grpc::CallbackServerContext* context, const v1::WatchAffordancesRequest* request) override;

  // Ends every open watch stream with UNAVAILABLE (before shutdown).
  void CloseStreams();

 private:
  struct Watchers;
  const SnapshotHolder* holder_;
  ChangeLog* log_;
  ArenaAllocator<v1::FindObjectsRequest, v1::FindObjectsResponse> find_objects_allocator_;
  ArenaAllocator<v1::FindSubstitutesRequest, v1::FindSubstitutesResponse> substitutes_allocator_;
  ArenaAllocator<v1::ScoreRelationsRequest, v1::ScoreRelationsResponse> score_allocator_;
  QueryLimits limits_;
  const Authorizer* auth_;
  std::shared_ptr<Watchers> watchers_;
};

}  // namespace roar::server
