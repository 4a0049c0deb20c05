// roar-train-worker: runs one training job for roar-server (spawned by it,
// the training data on stdin, phases and the result on stdout; see
// training_worker.h). Not meant to be run by hand.
#include <unistd.h>

#include <cstdio>

#include "learning/training_worker.h"

int main(int argc, char**) {
  if (argc != 1 || ::isatty(0)) {
    std::fprintf(stderr,
                 "roar-train-worker: runs a training job for roar-server, which starts it; not "
                 "meant to be run by hand\n");
    return 2;
  }
  return roar::server::TrainingWorkerMain(0, 1);
}
