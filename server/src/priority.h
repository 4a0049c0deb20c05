// Lowering the scheduling priority of the training work: the training
// thread, its database backend and the training worker process.
#pragma once

#include <sys/types.h>

#include <vector>

#include "absl/status/status.h"

namespace roar::server {

// Gives a thread or process (Linux: both are tasks; serving threads keep
// theirs) the scheduling policy SCHED_IDLE — it runs only on a processor
// nothing else wants, and any waking serving thread preempts it at once —
// and, should a later policy change lift that, the niceness `nice`.
// With `cpus` (not empty) the task is also restricted to those processors.
absl::Status LowerPriority(pid_t task, int nice, const std::vector<int>& cpus = {});

}  // namespace roar::server
