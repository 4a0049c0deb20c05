// AffordanceService (roar.v1): reads from the read model, and the watch stream.
#pragma once

#include <memory>

#include "read/affordance_queries.h"
#include "rpc/auth.h"
#include "read/change_log.h"
#include "read/read_model.h"
#include "rpc/stream_budget.h"
#include "roar/v1/affordance.grpc.pb.h"

namespace roar::server {

// Every method is raw (unary_call.h), so that malformed request bytes get
// INVALID_ARGUMENT naming the message; GetAffordances' default reply is also
// served from bytes serialised once per object, so that it adds next to
// nothing to gRPC's cost.
using AffordanceServiceBase = v1::AffordanceService::WithRawCallbackMethod_GetAffordances<
    v1::AffordanceService::WithRawCallbackMethod_FindObjects<
        v1::AffordanceService::WithRawCallbackMethod_FindSubstitutes<
            v1::AffordanceService::WithRawCallbackMethod_ScoreRelations<
                v1::AffordanceService::WithRawCallbackMethod_WatchAffordances<
                    v1::AffordanceService::CallbackService>>>>>;

class AffordanceServiceImpl final : public AffordanceServiceBase {
 public:
  // `streams` bounds the open watch streams (with the health service's);
  // `lexical` (may be null: off) answers for objects never observed.
  AffordanceServiceImpl(const SnapshotHolder* holder, ChangeLog* log, QueryLimits limits,
                        const Authorizer* auth, StreamBudget* streams,
                        const LexicalInference* lexical = nullptr);
  ~AffordanceServiceImpl() override;

  grpc::ServerUnaryReactor* GetAffordances(grpc::CallbackServerContext* context,
                                           const grpc::ByteBuffer* request,
                                           grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* FindObjects(grpc::CallbackServerContext* context,
                                        const grpc::ByteBuffer* request,
                                        grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* FindSubstitutes(grpc::CallbackServerContext* context,
                                            const grpc::ByteBuffer* request,
                                            grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* ScoreRelations(grpc::CallbackServerContext* context,
                                           const grpc::ByteBuffer* request,
                                           grpc::ByteBuffer* response) override;
  grpc::ServerWriteReactor<grpc::ByteBuffer>* WatchAffordances(
      grpc::CallbackServerContext* context, const grpc::ByteBuffer* request) override;

  // Ends every open watch stream with UNAVAILABLE (before shutdown).
  void CloseStreams();

 private:
  struct Watchers;
  const SnapshotHolder* holder_;
  ChangeLog* log_;
  QueryLimits limits_;
  const Authorizer* auth_;
  StreamBudget* streams_;
  const LexicalInference* lexical_;
  std::shared_ptr<Watchers> watchers_;
};

}  // namespace roar::server
