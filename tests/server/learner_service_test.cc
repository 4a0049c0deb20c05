// The LearnerService contract over gRPC: bad input is INVALID_ARGUMENT naming
// the field, unknown jobs and models NOT_FOUND, retried requests start one
// job, jobs list newest first.
#include <fstream>

#include "learning_helpers.h"

namespace roar::server {
namespace {
using roar::testing::FreshDatabase;
using roar::testing::LearningServerOptions;
using roar::testing::ObserveCells;
using roar::testing::StartServerWith;
using roar::testing::TestCell;
using roar::testing::ThorAffordances;
using roar::testing::TempDir;
using roar::testing::WaitForJob;

class LearnerService : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = StartServerWith(LearningServerOptions(FreshDatabase(), {"ha"}));
    ASSERT_NE(server_, nullptr);
    client_ = std::make_unique<Client>(ClientOptions{.address = server_->address()});
  }
  absl::StatusOr<v1::StartTrainingResponse> Start(const std::string& learner,
                                                  std::map<std::string, std::string> params = {},
                                                  const std::string& request_id = "") {
    v1::StartTrainingRequest req;
    req.set_learner(learner);
    for (auto& [k, v] : params) (*req.mutable_parameters())[k] = v;
    req.set_request_id(request_id);
    return client_->StartTraining(req);
  }
  std::unique_ptr<Server> server_;
  std::unique_ptr<Client> client_;
};

TEST_F(LearnerService, BadRequestsNameWhatIsWrong) {
  auto unknown = Start("svm");
  EXPECT_EQ(unknown.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(unknown.status().message().find("learner: 'svm' is not one of ha, mmr"),
            std::string::npos)
      << unknown.status();
  auto param = Start("ha", {{"depth", "3"}});
  EXPECT_EQ(param.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(param.status().message().find("parameters of ha: unknown parameter 'depth'; known: "),
            std::string::npos)
      << param.status();
  EXPECT_EQ(Start("ha", {}, std::string(201, 'x')).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(client_->GetJob("seven").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(client_->GetJob("").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(client_->GetJob("999").status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(client_->CancelJob("999").status().code(), absl::StatusCode::kNotFound)
      << client_->CancelJob("999").status();
  EXPECT_EQ(client_->ActivateModel(0).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(client_->ActivateModel(5).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(client_->RollbackModel().status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(client_->ListJobs(5000).status().code(), absl::StatusCode::kInvalidArgument);
}

// A parameter value the learner would refuse is refused at the call, by the
// learner's own rule, naming the parameter and what it may be; no job is made.
TEST_F(LearnerService, BadParameterValuesAreRefusedBeforeAJobIsMade) {
  const std::vector<std::pair<std::map<std::string, std::string>, std::string>> cases = {
      {{{"dims", "-5"}}, "parameters of ha: parameter dims=-5: expected an integer in [1, 1000]"},
      {{{"dims", "abc"}}, "parameters of ha: parameter dims=abc: expected an integer in [1, 1000]"},
      {{{"absent_weight", "nan"}},
       "parameters of ha: parameter absent_weight=nan: expected a number in [0, 1]"},
      {{{"solver", "quantum"}},
       "parameters of ha: parameter solver=quantum: expected one of sparse, dense"}};
  for (const auto& [params, message] : cases) {
    auto started = Start("ha", params);
    EXPECT_EQ(started.status().code(), absl::StatusCode::kInvalidArgument)
        << message << ": " << started.status();
    EXPECT_NE(started.status().message().find(message), std::string::npos) << started.status();
  }
  auto jobs = client_->ListJobs();
  ROAR_ASSERT_OK(jobs);
  EXPECT_EQ(jobs->jobs_size(), 0) << "a refused call made a job";
  ROAR_EXPECT_OK(Start("ha", {{"dims", "4"}, {"absent_weight", "0.3"}}));
}

TEST_F(LearnerService, ARetriedRequestStartsOneJob) {
  auto a = Start("ha", {}, "retry-1");
  ROAR_ASSERT_OK(a);
  auto b = Start("ha", {}, "retry-1");
  ROAR_ASSERT_OK(b);
  EXPECT_EQ(a->job_id(), b->job_id());
  auto c = Start("", {{"dims", "4"}});  // the server's first learner
  ROAR_ASSERT_OK(c);
  EXPECT_NE(c->job_id(), a->job_id());
  auto jobs = client_->ListJobs();
  ROAR_ASSERT_OK(jobs);
  ASSERT_EQ(jobs->jobs_size(), 2);
  EXPECT_EQ(jobs->jobs(0).id(), c->job_id()) << "newest first";
  EXPECT_EQ(jobs->jobs(0).learner(), "ha");
  EXPECT_EQ(jobs->jobs(0).parameters().at("dims"), "4");
  EXPECT_EQ(jobs->jobs(0).trigger(), "request");
  EXPECT_TRUE(jobs->jobs(1).has_created_at());
  EXPECT_EQ(client_->ListJobs(1)->jobs_size(), 1);
}

TEST_F(LearnerService, AJobWithoutFactsIsSkippedAndSaysWhy) {
  auto job = Start("ha");
  ROAR_ASSERT_OK(job);
  auto done = WaitForJob(*client_, job->job_id());
  ROAR_ASSERT_OK(done);
  EXPECT_EQ(done->state(), v1::JOB_STATE_SKIPPED);
  EXPECT_EQ(done->error(), "no facts to learn from");
  EXPECT_EQ(done->model_version(), 0);
  EXPECT_TRUE(done->has_finished_at());
  EXPECT_EQ(client_->ListModels()->models_size(), 0);
}

TEST_F(LearnerService, ASucceededJobNamesItsModelAndLogsItsPhases) {
  std::vector<TestCell> imported, held_out;
  ThorAffordances(&imported, &held_out);
  ROAR_ASSERT_OK(ObserveCells(*client_, imported));
  auto job = Start("mmr", {{"loss", "squared"}});
  ROAR_ASSERT_OK(job);
  auto done = WaitForJob(*client_, job->job_id());
  ROAR_ASSERT_OK(done);
  ASSERT_EQ(done->state(), v1::JOB_STATE_SUCCEEDED) << done->error();
  EXPECT_DOUBLE_EQ(done->progress(), 1.0);
  std::string log;
  for (const auto& line : done->log()) log += line + "\n";
  for (const char* phase : {"reading the training data", "validating mmr", "fitting",
                            "predicting", "storing the model", "promoted: log-loss",
                            "of the base rate (skill ", "; no model was active"}) {
    EXPECT_NE(log.find(phase), std::string::npos) << phase << "\n" << log;
  }
  auto models = client_->ListModels();
  ROAR_ASSERT_OK(models);
  ASSERT_EQ(models->models_size(), 1);
  EXPECT_EQ(models->models(0).version(), done->model_version());
  EXPECT_EQ(models->models(0).learner(), "mmr");
  EXPECT_EQ(models->models(0).parameters().at("loss"), "squared");
}

// With --auth writes, reading jobs and models needs no token; training,
// cancelling, activating and rolling back need an admin token (a writer's is
// too weak).
TEST(LearnerServiceAuth, TrainingAndModelsNeedAnAdminToken) {
  TempDir dir;
  auto options = LearningServerOptions(FreshDatabase(), {"ha"});
  options.auth = AuthMode::kWrites;
  options.admin_token_file = dir.path() / "admin.token";
  auto server = StartServerWith(options);
  ASSERT_NE(server, nullptr);
  std::ifstream in(dir.path() / "admin.token");
  std::string admin;
  std::getline(in, admin);
  ASSERT_FALSE(admin.empty());
  auto client_with = [&](const std::string& token) {
    return std::make_unique<Client>(
        ClientOptions{.address = server->address(), .max_attempts = 1, .token = token});
  };
  auto anonymous = client_with("");
  ROAR_EXPECT_OK(anonymous->ListModels());
  ROAR_EXPECT_OK(anonymous->ListJobs());
  v1::StartTrainingRequest req;
  req.set_learner("ha");
  EXPECT_EQ(anonymous->StartTraining(req).status().code(), absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(anonymous->RollbackModel().status().code(), absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(anonymous->ActivateModel(1).status().code(), absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(anonymous->CancelJob("1").status().code(), absl::StatusCode::kUnauthenticated);

  auto as_admin = client_with(admin);
  v1::CreateTokenRequest create;
  create.set_role(v1::TOKEN_ROLE_WRITER);
  create.set_name("robot");
  auto writer_token = as_admin->CreateToken(create);
  ROAR_ASSERT_OK(writer_token);
  auto writer = client_with(writer_token->secret());
  EXPECT_EQ(writer->StartTraining(req).status().code(), absl::StatusCode::kPermissionDenied);
  auto started = as_admin->StartTraining(req);
  ROAR_ASSERT_OK(started);
  ROAR_EXPECT_OK(anonymous->GetJob(started->job_id()));
}

}  // namespace
}  // namespace roar::server
