// The training worker's side of its wire format (training_worker.h): a
// malformed request from the server is an error the worker reports, never a
// crash or an allocation the message cannot back.
#include "learning/training_worker.h"

#include <unistd.h>

#include <cstdint>
#include <string>

#include "gtest/gtest.h"

namespace roar::server {
namespace {

void U64(std::string* out, uint64_t v) { out->append(reinterpret_cast<const char*>(&v), sizeof v); }
void F64(std::string* out, double v) { out->append(reinterpret_cast<const char*>(&v), sizeof v); }

// A request frame ('q', u64 length, payload) up to the facts count, which is
// `facts`, with `tail` after it.
std::string Request(uint64_t facts, const std::string& tail) {
  std::string p;
  U64(&p, 2);
  p += "ha";     // learner
  U64(&p, 0);    // parameters: an empty map
  F64(&p, 0.1);  // validation fraction
  F64(&p, 0.2);  // prediction floor
  U64(&p, 50);   // predictions per object
  U64(&p, 0);    // fault: none
  U64(&p, 19);   // session niceness
  U64(&p, facts);
  p += tail;
  std::string frame(1, 'q');
  U64(&frame, p.size());
  return frame + p;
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

TEST(TrainingWorker, ACountTheRequestCannotHoldIsAnErrorNotACrash) {
  for (uint64_t facts : {uint64_t{1} << 60, uint64_t{1000}}) {
    std::string output;
    EXPECT_EQ(RunWorker(Request(facts, std::string(64, '\0')), &output), 1) << facts;
    ASSERT_FALSE(output.empty()) << facts;
    EXPECT_EQ(output[0], 'e') << "an error message, for " << facts << " facts";
    EXPECT_NE(output.find("malformed request"), std::string::npos) << output;
  }
}

TEST(TrainingWorker, ATruncatedRequestIsAnError) {
  std::string output;
  std::string request = Request(1, "");
  // The facts count says one, and the message ends there.
  EXPECT_EQ(RunWorker(request, &output), 1);
  EXPECT_NE(output.find("malformed request"), std::string::npos) << output;
}

}  // namespace
}  // namespace roar::server
