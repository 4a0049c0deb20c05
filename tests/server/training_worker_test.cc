// The wire format between the server and its training worker
// (training_worker.h, proto/roar/worker/training_worker.proto): a malformed
// message at either end is an error that end reports, never a crash, a wait
// for bytes that cannot come, or an allocation the message cannot back.
#include "learning/training_worker.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <stop_token>
#include <string>
#include <vector>

#include "gtest/gtest.h"
#include "roar/worker/training_worker.pb.h"
#include "roar_testing.h"

namespace roar::server {
namespace {

// A frame: `length` in host byte order, then `payload`.
std::string Frame(uint64_t length, const std::string& payload) {
  std::string out(reinterpret_cast<const char*>(&length), sizeof length);
  return out + payload;
}

std::string Frame(const worker::Request& request) {
  const std::string payload = request.SerializeAsString();
  return Frame(payload.size(), payload);
}

worker::Request ValidRequest() {
  worker::Request r;
  r.set_learner("ha");
  r.set_validation_fraction(0.1);
  r.set_prediction_floor(0.2);
  r.set_predictions_per_object(50);
  r.set_session_nice(19);
  return r;
}

// Runs the worker's main on `input`; returns its exit code and what it wrote.
int RunWorker(const std::string& input, std::string* output) {
  int in[2], out[2];
  if (::pipe(in) != 0 || ::pipe(out) != 0) return -1;
  EXPECT_EQ(::write(in[1], input.data(), input.size()), static_cast<ssize_t>(input.size()));
  ::close(in[1]);
  const int code = TrainingWorkerMain(in[0], out[1]);
  ::close(in[0]);
  ::close(out[1]);
  char buf[4096];
  ssize_t n;
  while ((n = ::read(out[0], buf, sizeof buf)) > 0) output->append(buf, static_cast<size_t>(n));
  ::close(out[0]);
  return code;
}

// The first event of a worker's output (an empty one if there is none).
worker::Event FirstEvent(const std::string& output) {
  worker::Event e;
  uint64_t n = 0;
  if (output.size() < sizeof n) return e;
  std::memcpy(&n, output.data(), sizeof n);
  EXPECT_LE(n, output.size() - sizeof n);
  EXPECT_TRUE(e.ParseFromString(output.substr(sizeof n, n)));
  return e;
}

void ExpectMalformedRequest(const std::string& input, const std::string& what) {
  std::string output;
  EXPECT_EQ(RunWorker(input, &output), 1) << what;
  const worker::Event e = FirstEvent(output);
  ASSERT_EQ(e.event_case(), worker::Event::kError) << what;
  EXPECT_EQ(e.error().code(), static_cast<int>(absl::StatusCode::kInternal)) << what;
  EXPECT_NE(e.error().message().find("malformed request"), std::string::npos) << what;
}

TEST(TrainingWorker, ALengthNoMessageCanHaveIsAnErrorNotAWait) {
  for (uint64_t length : {uint64_t{1} << 60, std::numeric_limits<uint64_t>::max(),
                          uint64_t{std::numeric_limits<int32_t>::max()} + 1}) {
    ExpectMalformedRequest(Frame(length, std::string(64, '\0')), std::to_string(length));
  }
}

TEST(TrainingWorker, AGarbledRequestIsAnError) {
  ExpectMalformedRequest(Frame(16, std::string(16, '\xff')), "16 bytes of 0xff");
}

TEST(TrainingWorker, ATruncatedRequestIsAnError) {
  worker::Request r = ValidRequest();
  worker::Fact* f = r.add_facts();
  f->set_object(std::string(100, 'o'));
  f->set_action("cut");
  f->set_role("with");
  f->set_score(1);
  f->set_weight(1);
  std::string payload = r.SerializeAsString();
  // The last fact ends 10 bytes short of what its length says.
  payload.resize(payload.size() - 10);
  ExpectMalformedRequest(Frame(payload.size(), payload), "a truncated fact");
}

TEST(TrainingWorker, AFaultItDoesNotKnowIsAnError) {
  worker::Request r = ValidRequest();
  r.set_fault(static_cast<worker::Fault>(7));
  ExpectMalformedRequest(Frame(r), "fault 7");
}

// Both ends: the worker's error reaches the server with its code and message.
TEST(TrainingWorker, TheWorkersErrorReachesTheServerWithItsCode) {
  absl::StatusOr<std::filesystem::path> worker = TrainingWorkerPath({});
  ASSERT_TRUE(worker.ok()) << worker.status();
  TrainingRequest request;
  request.learner = "ha";  // and no facts
  std::stop_source stop;
  std::vector<std::string> phases;
  WorkerEvents events;
  events.phase = [&](const std::string& text, double) { phases.push_back(text); };
  absl::StatusOr<TrainingResult> result =
      TrainInWorker(request, *worker, std::chrono::steady_clock::now() + std::chrono::hours(1),
                    "--training-time-limit 3600 s", stop.get_token(), events);
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().code(), absl::StatusCode::kFailedPrecondition) << result.status();
  EXPECT_EQ(result.status().message(), "no facts to learn from");
  EXPECT_TRUE(phases.empty());
}

// The server's end: a worker that sends a length no message can have is
// stopped at once with an error (not waited for until the deadline).
TEST(TrainingWorker, TheServerStopsAWorkerThatSendsAMalformedFrame) {
  roar::testing::TempDir dir;
  const std::filesystem::path script = dir.path() / "bad-worker";
  {
    std::ofstream out(script);
    out << "#!/bin/sh\nprintf '\\377\\377\\377\\377\\377\\377\\377\\377'\nexec sleep 600\n";
  }
  ASSERT_EQ(::chmod(script.c_str(), 0755), 0);
  TrainingRequest request;
  request.learner = "ha";
  std::stop_source stop;
  absl::StatusOr<TrainingResult> result =
      TrainInWorker(request, script, std::chrono::steady_clock::now() + std::chrono::hours(1),
                    "--training-time-limit 3600 s", stop.get_token(), WorkerEvents{});
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().code(), absl::StatusCode::kInternal) << result.status();
  EXPECT_NE(result.status().message().find("malformed message"), std::string::npos)
      << result.status();
}

}  // namespace
}  // namespace roar::server
