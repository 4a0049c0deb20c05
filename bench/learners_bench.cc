// Benchmark of the learners on synthetic tensors with a planted rank-20
// structure: fit time, time to predict every missing cell of 1,000 objects,
// peak RSS and recovery, side by side with a dense Eigen SVD (ha) and a
// full-kernel dual solve (mmr) where those fit. Each run is a child process
// so that its peak RSS is its own. Prints a Markdown table.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <iostream>
#include <random>
#include <sstream>
#include <string>
#include <unordered_set>
#include <vector>

#include "absl/strings/str_split.h"
#include "roar/common/args.h"
#include "roar/learners/learner.h"
#include "roar/learners/metrics.h"

namespace {

using roar::learners::CellKey;
using roar::learners::RelationTensor;

constexpr int kActions = 100, kRoles = 20, kRank = 20;  // 2,000 columns, rank 20

// A planted rank-20 tensor (a Tucker structure): every object has one of 20
// types, every action one of 10 kinds and every role one of 5, and a cell
// holds when its (type, kind, kind) is one of a random 30 % of the 1,000
// combinations; the unfolded object × column matrix has rank 20. 5 % of the
// labels are
// flipped (noise). `known` random cells (5 % of the grid, both labels) are
// observed; 20,000 other cells are held out.
struct Synthetic {
  RelationTensor tensor;
  std::vector<CellKey> held;
  std::vector<double> labels;
};

Synthetic Make(int64_t known, uint64_t seed) {
  const int64_t objects = std::max<int64_t>(100, known / 100);
  std::mt19937_64 rng(seed);
  std::bernoulli_distribution holds(0.3), flip(0.05);
  constexpr int kActionKinds = 10, kRoleKinds = 5;
  std::vector<char> pattern(static_cast<size_t>(kRank * kActionKinds * kRoleKinds));
  for (auto& v : pattern) v = holds(rng);
  auto kinds = [&](int64_t n, int count) {
    std::vector<int> k(static_cast<size_t>(n));
    std::uniform_int_distribution<int> pick(0, count - 1);
    for (auto& v : k) v = pick(rng);
    return k;
  };
  const std::vector<int> type = kinds(objects, kRank), action_kind = kinds(kActions, kActionKinds),
                         role_kind = kinds(kRoles, kRoleKinds);
  auto truth = [&](const CellKey& k) {
    const int t = type[static_cast<size_t>(k.object)];
    const int a = action_kind[static_cast<size_t>(k.action)];
    const int r = role_kind[static_cast<size_t>(k.role)];
    return pattern[static_cast<size_t>((t * kActionKinds + a) * kRoleKinds + r)];
  };
  std::uniform_int_distribution<int32_t> po(0, static_cast<int32_t>(objects - 1)),
      pa(0, kActions - 1), pr(0, kRoles - 1);
  Synthetic s;
  for (int64_t o = 0; o < objects; ++o) s.tensor.AddObject("o" + std::to_string(o));
  for (int i = 0; i < kActions; ++i) s.tensor.AddAction("a" + std::to_string(i));
  for (int i = 0; i < kRoles; ++i) s.tensor.AddRole("r" + std::to_string(i));
  std::unordered_set<uint64_t> used;
  while (static_cast<int64_t>(s.tensor.cells().size()) < known) {
    const CellKey k{po(rng), pa(rng), pr(rng)};
    if (!used.insert(roar::learners::PackKey(k)).second) continue;
    (void)s.tensor.AddIds(k, (truth(k) != 0) != flip(rng) ? 1.0 : 0.0, 1.0);
  }
  while (s.held.size() < 20000) {
    const CellKey k{po(rng), pa(rng), pr(rng)};
    if (!used.insert(roar::learners::PackKey(k)).second) continue;
    s.held.push_back(k);
    s.labels.push_back(truth(k) ? 1.0 : 0.0);
  }
  return s;
}

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

// One measured configuration, run in this (child) process; prints a line.
int RunOne(int64_t known, const std::string& learner, const std::string& params, int threads) {
  Synthetic s = Make(known, 42);
  roar::learners::FitOptions options;
  options.threads = threads;
  const std::vector<std::string> pairs = absl::StrSplit(params, ',', absl::SkipEmpty());
  for (const std::string& kv : pairs) {
    std::vector<std::string> p = absl::StrSplit(kv, absl::MaxSplits('=', 1));
    options.params[p[0]] = p.size() > 1 ? p[1] : "";
  }
  // Progress with elapsed time on stderr, to see where a fit spends it.
  const auto begin = std::chrono::steady_clock::now();
  options.progress = [&](double f, std::string_view msg) {
    std::cerr << Seconds(begin) << " s " << f << " " << msg << "\n";
  };
  auto made = roar::learners::MakeLearner(learner);
  if (!made.ok()) return 1;
  // The fastest of up to 3 fits, repeated while they take under 6 s in all:
  // a fit measured once is much of the noise of a shared machine.
  absl::StatusOr<std::unique_ptr<roar::learners::Model>> model;
  double fit = 0, spent = 0;
  for (int rep = 0; rep < 3 && (rep == 0 || spent < 6.0); ++rep) {
    const auto start = std::chrono::steady_clock::now();
    model = (*made)->Fit(s.tensor, options);
    const double t = Seconds(start);
    fit = rep == 0 ? t : std::min(fit, t);
    spent += t;
    if (!model.ok()) {
      std::cout << "error " << model.status().message() << "\n";
      return 1;
    }
  }
  // Every missing cell of 1,000 objects.
  std::vector<CellKey> cells;
  const int32_t objects = std::min<int32_t>(1000, s.tensor.objects().size());
  for (int32_t o = 0; o < objects; ++o) {
    for (int32_t a = 0; a < kActions; ++a) {
      for (int32_t r = 0; r < kRoles; ++r) {
        if (!s.tensor.Find({o, a, r})) cells.push_back({o, a, r});
      }
    }
  }
  std::vector<roar::learners::Prediction> preds(cells.size());
  const auto pstart = std::chrono::steady_clock::now();
  (*model)->Predict(cells, preds);
  const double predict = Seconds(pstart);
  std::vector<roar::learners::Prediction> held(s.held.size());
  (*model)->Predict(s.held, held);
  std::vector<double> scores;
  for (const auto& p : held) scores.push_back(p.score);
  std::cout << "fit " << fit << " predict " << predict << " cells " << cells.size() << " accuracy "
            << roar::learners::Accuracy(s.labels, scores) << " auc "
            << roar::learners::RocAuc(s.labels, scores) << "\n";
  return 0;
}

struct Config {
  std::string name, learner, params;
  int64_t max_known;  // the largest size it runs on
};

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> sizes = {"20000", "100000", "1000000"};
  int threads = 2;
  std::string child;
  roar::cli::ArgParser p("roar-bench-learners", "[--sizes N,...] [--threads N]",
                         "Fits both learners and their baselines on synthetic planted tensors "
                         "and prints a Markdown table.");
  p.Option("sizes", &sizes, "N,...", "numbers of known cells")
      .Option("threads", &threads, "N", "worker threads of each fit")
      .Option("child", &child, "SPEC", "internal: run one configuration");
  if (auto exit_code = p.ParseMain(argc, argv)) return *exit_code;
  if (!child.empty()) {
    std::vector<std::string> f = absl::StrSplit(child, absl::MaxSplits(':', 2));
    return RunOne(std::stoll(f[0]), f[1], f.size() > 2 ? f[2] : "", threads);
  }
  const std::vector<Config> configs = {
      {"ha (Spectra, sparse)", "ha", "dims=20,calibration=train", 1LL << 40},
      {"ha baseline: dense Eigen SVD", "ha", "dims=20,calibration=train,solver=dense", 100000},
      {"mmr hinge (low-rank primal DCD)", "mmr", "rank=24,negatives=2,calibration=train",
       1LL << 40},
      {"mmr squared (low-rank PCG)", "mmr", "loss=squared,rank=24,calibration=train", 1LL << 40},
      {"mmr baseline: full-kernel dual", "mmr", "solver=dual,negatives=1,calibration=train", 20000},
  };
  std::cout << "| known cells | objects | learner | fit s | predict s (cells) | peak RSS MiB | "
               "accuracy | AUC |\n|---|---|---|---|---|---|---|---|\n";
  for (const std::string& size : sizes) {
    const int64_t known = std::stoll(size);
    for (const Config& c : configs) {
      if (known > c.max_known) continue;
      int fds[2];
      if (pipe(fds) != 0) return 1;
      const pid_t pid = fork();
      if (pid == 0) {
        dup2(fds[1], 1);
        close(fds[0]);
        std::vector<std::string> args = {argv[0], "--threads", std::to_string(threads), "--child",
                                         size + ":" + c.learner + ":" + c.params};
        std::vector<char*> cargs;
        for (auto& a : args) cargs.push_back(a.data());
        cargs.push_back(nullptr);
        execv(argv[0], cargs.data());
        _exit(127);
      }
      close(fds[1]);
      std::string out;
      char buf[512];
      for (ssize_t n; (n = read(fds[0], buf, sizeof buf)) > 0;)
        out.append(buf, static_cast<size_t>(n));
      close(fds[0]);
      int status = 0;
      struct rusage usage {};
      wait4(pid, &status, 0, &usage);
      std::istringstream in(out);
      std::string k;
      double fit = 0, predict = 0, cells = 0, accuracy = 0, auc = 0;
      in >> k >> fit >> k >> predict >> k >> cells >> k >> accuracy >> k >> auc;
      std::cout << "| " << known << " | " << std::max<int64_t>(100, known / 100) << " | " << c.name
                << " | " << std::fixed << std::setprecision(2) << fit << " | " << predict << " ("
                << std::setprecision(0) << cells << ") | " << std::setprecision(0)
                << usage.ru_maxrss / 1024.0 << " | " << std::setprecision(3) << accuracy << " | "
                << auc << " |" << (status == 0 ? "" : " (failed: " + out + ")") << std::endl;
    }
  }
  return 0;
}
