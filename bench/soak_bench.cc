// roar-bench-soak: mixed reads and writes at a fixed rate for a minute,
// against roar-server on its embedded PostgreSQL, run as a process of its own
// (the roar-server next to this program); counts errors and samples the
// server's resident memory to show it stays flat. Optionally also calls to
// unknown methods and a kill -9 of the postmaster every so often: then it
// counts acknowledged observations lost and the share of the time writes were
// available. The unknown-method caller is a process of its own too (this
// program again, with --unknown-client).
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <malloc.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <condition_variable>
#include <cstring>
#include <future>
#include <mutex>
#include <optional>
#include <pqxx/pqxx>
#include <set>
#include <sstream>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <thread>
#include <vector>

#include "roar/client/client.h"
#include "roar/common/args.h"

namespace {

using Clock = std::chrono::steady_clock;
namespace v1 = roar::v1;

// Resident memory of process `pid`, MiB (0 once it is gone).
double RssMiB(pid_t pid) {
  std::ifstream statm("/proc/" + std::to_string(pid) + "/statm");
  long pages = 0, resident = 0;
  statm >> pages >> resident;
  return resident * static_cast<double>(::sysconf(_SC_PAGESIZE)) / (1 << 20);
}

// roar-server as a child process: its log goes to this program's stderr, and
// the address it serves and its cluster's socket are read from it.
class ServerProcess {
 public:
  ~ServerProcess() { Stop(); }

  bool Start(const std::string& binary, const std::vector<std::string>& flags) {
    int err[2];
    if (::pipe(err) != 0) return false;
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, err[1], STDERR_FILENO);
    posix_spawn_file_actions_addclose(&actions, err[0]);
    std::vector<std::string> words = {binary};
    words.insert(words.end(), flags.begin(), flags.end());
    std::vector<char*> argv;
    for (auto& w : words) argv.push_back(w.data());
    argv.push_back(nullptr);
    const int spawned = ::posix_spawn(&pid_, binary.c_str(), &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    ::close(err[1]);
    if (spawned != 0) {
      ::close(err[0]);
      std::cerr << "roar-bench-soak: cannot run " << binary << ": " << std::strerror(spawned)
                << "\n";
      pid_ = 0;
      return false;
    }
    reader_ = std::thread([this, fd = err[0]] { Read(fd); });
    std::unique_lock lock(mu_);
    cv_.wait_for(lock, std::chrono::minutes(5),
                 [&] { return ended_ || (!address_.empty() && !socket_dir_.empty()); });
    return !address_.empty() && !socket_dir_.empty();
  }

  // Ends the server (SIGTERM) and waits for it.
  void Stop() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      int status = 0;
      ::waitpid(pid_, &status, 0);
      pid_ = 0;
    }
    if (reader_.joinable()) reader_.join();
  }

  pid_t pid() const { return pid_; }
  std::string address() {
    std::lock_guard lock(mu_);
    return address_;
  }
  // The cluster's connection string (its socket directory is kept across
  // restarts; the port is in the socket's name).
  std::string conninfo() {
    std::string dir;
    {
      std::lock_guard lock(mu_);
      dir = socket_dir_;
    }
    std::string port = "5432";
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
      const std::string name = e.path().filename().string();
      if (name.starts_with(".s.PGSQL.") && !name.ends_with(".lock")) port = name.substr(9);
    }
    return "host=" + dir + " port=" + port + " user=postgres dbname=roar";
  }

 private:
  static std::string Value(const std::string& line, const std::string& key) {
    auto at = line.find(" " + key + "=");
    if (at == std::string::npos) return "";
    at += key.size() + 2;
    return line.substr(at, line.find(' ', at) - at);
  }

  void Read(int fd) {
    std::string pending;
    char buf[4096];
    for (ssize_t n; (n = ::read(fd, buf, sizeof buf)) > 0;) {
      pending.append(buf, n);
      for (size_t eol; (eol = pending.find('\n')) != std::string::npos;) {
        const std::string line = pending.substr(0, eol);
        pending.erase(0, eol + 1);
        std::cerr << line << "\n";
        std::lock_guard lock(mu_);
        if (line.find(" event=server_started ") != std::string::npos) {
          address_ = "127.0.0.1:" + Value(line, "port");
        } else if (line.find(" event=embedded_postgres_started ") != std::string::npos) {
          socket_dir_ = Value(line, "socket_dir");
        }
        cv_.notify_all();
      }
    }
    ::close(fd);
    std::lock_guard lock(mu_);
    ended_ = true;
    cv_.notify_all();
  }

  pid_t pid_ = 0;
  std::thread reader_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::string address_, socket_dir_;
  bool ended_ = false;
};

// The embedded postmaster's pid (first line of postmaster.pid; 0 if none).
pid_t PostmasterPid(const std::string& data_dir) {
  std::ifstream in(data_dir + "/postmaster.pid");
  long pid = 0;
  in >> pid;
  return static_cast<pid_t>(pid);
}

v1::Observation Obs(int object, int column, double score) {
  v1::Observation o;
  o.set_object("obj" + std::to_string(object));
  o.set_action("act" + std::to_string(column % 20));
  o.set_role("role" + std::to_string(column / 20));
  o.set_score(score);
  o.set_source(v1::SOURCE_EXECUTION);
  return o;
}

// Calls `qps` unknown methods a second, each with a new name, for `seconds`;
// prints "CALLS UNEXPECTED" (answers other than UNIMPLEMENTED).
int UnknownClient(const std::string& address, int qps, double seconds) {
  auto channel = grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  grpc::GenericStub stub(channel);
  auto period = std::chrono::duration<double>(1.0 / qps);
  auto next = Clock::now();
  const auto end = next + std::chrono::duration_cast<Clock::duration>(
                              std::chrono::duration<double>(seconds));
  uint64_t calls = 0, unexpected = 0;
  for (uint64_t i = 0; Clock::now() < end; ++i) {
    std::this_thread::sleep_until(next);
    next += std::chrono::duration_cast<Clock::duration>(period);
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    grpc::Slice empty("");  // an empty message (a ByteBuffer needs one slice)
    grpc::ByteBuffer request(&empty, 1), response;
    std::promise<grpc::Status> done;
    stub.UnaryCall(&context, "/roar.v1.NoSuchService/Method" + std::to_string(i), {}, &request,
                   &response, [&](grpc::Status st) { done.set_value(st); });
    ++calls;
    if (done.get_future().get().error_code() != grpc::StatusCode::UNIMPLEMENTED) ++unexpected;
  }
  std::cout << calls << " " << unexpected << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 60;
  int objects = 2000;
  int read_qps = 1000;
  int write_batches = 20;
  int batch = 500;
  std::string data_dir = "/tmp/roar-bench-soak";
  bool json = false;
  bool learn = false;
  bool keep_data = false;
  double kill_every = 0;
  int unknown_qps = 0;
  std::string unknown_client;
  std::string server_binary =
      (std::filesystem::read_symlink("/proc/self/exe").parent_path().parent_path() / "server" /
       "roar-server")
          .string();
  roar::cli::ArgParser args(
      "roar-bench-soak", "[options]",
      "Mixed load for a while: GetAffordances and FindSubstitutes at --read-qps (open loop) and\n"
      "Observe batches at --write-batches per second, on roar-server (a process of its own) with\n"
      "its embedded PostgreSQL (fsync on). Writes re-observe existing cells, so the knowledge\n"
      "keeps its size and the server's resident memory must stay flat. Reports errors and the\n"
      "server's RSS every 5 s.");
  args.Option("seconds", &seconds, "S", "how long the mixed load runs")
      .Option("objects", &objects, "N", "objects in the knowledge (20 relations each)")
      .Option("read-qps", &read_qps, "N", "reads per second (half of them FindSubstitutes)")
      .Option("write-batches", &write_batches, "N", "Observe batches per second")
      .Option("batch", &batch, "N", "observations per batch")
      .Option("data-dir", &data_dir, "DIR", "embedded cluster (wiped first)")
      .Option("server", &server_binary, "PATH", "the roar-server to run")
      .Option("kill-postmaster-every", &kill_every, "S",
              "kill -9 the embedded postmaster every S seconds (0: never); the server restarts it")
      .Option("unknown-method-qps", &unknown_qps, "N",
              "calls per second to unknown methods, each with a new name (metrics on), from a "
              "process of their own")
      .Option("unknown-client", &unknown_client, "ADDR",
              "only call unknown methods of the server at ADDR (the soak runs itself so)")
      .Flag("learn", &learn, "with the server's background learning on (default: off)")
      .Flag("keep-data", &keep_data, "keep the data directory (and its postgres.log) at the end")
      .Flag("json", &json, "print the summary as JSON");
  if (auto exit_code = args.ParseMain(argc, argv)) return *exit_code;
  if (!unknown_client.empty()) return UnknownClient(unknown_client, std::max(1, unknown_qps), seconds);
  std::filesystem::remove_all(data_dir);
  std::vector<std::string> flags = {"--listen",       "127.0.0.1:0", "--data-dir", data_dir,
                                    "--learners",     learn ? "ha" : "off", "--drain-seconds",
                                    "0",              "--lexicon",   "off"};
  if (unknown_qps > 0) flags.insert(flags.end(), {"--metrics-listen", "127.0.0.1:0"});
  ServerProcess server;
  if (!server.Start(server_binary, flags)) {
    std::cerr << "roar-bench-soak: " << server_binary << " did not start (its log is above)\n";
    return 1;
  }
  const std::string address = server.address();
  roar::Client loader(roar::ClientOptions{.address = address,
                                          .deadline = std::chrono::seconds(60)});
  std::cerr << "loading " << objects << " objects x 20 relations...\n";
  for (int first = 0; first < objects; first += 25) {
    v1::ObserveRequest req;
    for (int i = first; i < std::min(objects, first + 25); ++i) {
      for (int r = 0; r < 20; ++r) {
        int column = (i * 7 + r * 13) % 200;
        auto* o = req.add_observations();
        *o = Obs(i, column, 1);
        o->set_predicate("p" + std::to_string(column));  // one planning predicate a column
      }
    }
    if (auto s = loader.Observe(req); !s.ok()) {
      std::cerr << "loading: " << s.status() << "\n";
      return 1;
    }
  }
  while (!loader.GetAffordances("obj" + std::to_string(objects - 1)).ok()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }

  std::atomic<uint64_t> reads{0}, read_errors{0}, writes{0}, write_errors{0};
  std::atomic<uint64_t> unknown_calls{0}, unknown_unexpected{0}, kills{0};
  // Every batch has its own request id, "soak-<b>", recorded in roar.requests
  // in the batch's transaction: an acknowledged one missing at the end was
  // acknowledged and lost.
  std::mutex ledger_mu;
  std::set<uint64_t> acked_ledger;
  std::vector<double> write_latency;  // seconds, of each acknowledged batch
  // Write availability: the time from a failed write to the next success
  // counts as down.
  double down_seconds = 0;
  auto start = Clock::now();
  auto end = start + std::chrono::duration<double>(seconds);
  std::vector<std::thread> threads;
  constexpr int kReaders = 2;
  for (int t = 0; t < kReaders; ++t) {
    threads.emplace_back([&, t] {
      roar::Client c(roar::ClientOptions{.address = address, .max_attempts = 1});
      auto period = std::chrono::duration<double>(kReaders / static_cast<double>(read_qps));
      auto next = Clock::now();
      for (uint64_t i = t; Clock::now() < end; i += kReaders) {
        std::this_thread::sleep_until(next);
        next += std::chrono::duration_cast<Clock::duration>(period);
        int object = static_cast<int>((i * 7919) % objects);
        absl::Status status;
        if (i % 2 == 0) {
          status = c.GetAffordances("obj" + std::to_string(object)).status();
        } else {
          v1::FindSubstitutesRequest req;
          req.set_missing_object("obj" + std::to_string(object));
          for (int k = 1; k <= 50; ++k) {
            req.add_scene_objects("obj" + std::to_string((object + k * 31) % objects));
          }
          status = c.FindSubstitutes(req).status();
        }
        ++reads;
        if (!status.ok() && read_errors++ == 0) std::cerr << "first read error: " << status << "\n";
      }
    });
  }
  threads.emplace_back([&] {
    roar::Client c(roar::ClientOptions{.address = address, .max_attempts = 1});
    auto period = std::chrono::duration<double>(1.0 / write_batches);
    auto next = Clock::now();
    bool failing = false;
    Clock::time_point failing_since = Clock::now();
    for (uint64_t b = 0; Clock::now() < end; ++b) {
      std::this_thread::sleep_until(next);
      next += std::chrono::duration_cast<Clock::duration>(period);
      if (Clock::now() > next + std::chrono::seconds(1)) next = Clock::now();  // after an outage
      v1::ObserveRequest req;
      for (int k = 0; k < batch; ++k) {
        int i = static_cast<int>((b * batch + k) % objects);
        *req.add_observations() = Obs(i, (i * 7 + (k % 20) * 13) % 200, k % 2 ? 1.0 : 0.8);
      }
      req.set_request_id("soak-" + std::to_string(b));
      writes += batch;
      const auto sent = Clock::now();
      if (auto r = c.Observe(req); !r.ok()) {
        if (kill_every <= 0 && write_errors == 0) {
          std::cerr << "first write error: " << r.status() << "\n";
        }
        write_errors += batch;
        if (!failing) failing = true, failing_since = sent;
      } else {
        std::lock_guard lock(ledger_mu);
        acked_ledger.insert(b);
        write_latency.push_back(std::chrono::duration<double>(Clock::now() - sent).count());
        if (failing) {
          const double down = std::chrono::duration<double>(Clock::now() - failing_since).count();
          down_seconds += down;
          failing = false;
          std::cerr << "writes were down for " << down << " s\n";
        }
      }
    }
    if (failing) {
      std::lock_guard lock(ledger_mu);
      down_seconds += std::chrono::duration<double>(Clock::now() - failing_since).count();
    }
  });
  if (unknown_qps > 0) {
    threads.emplace_back([&] {
      int out[2];
      if (::pipe(out) != 0) {
        ++unknown_unexpected;
        return;
      }
      posix_spawn_file_actions_t actions;
      posix_spawn_file_actions_init(&actions);
      posix_spawn_file_actions_adddup2(&actions, out[1], STDOUT_FILENO);
      posix_spawn_file_actions_addclose(&actions, out[0]);
      const std::string qps = std::to_string(unknown_qps), secs = std::to_string(seconds);
      std::vector<std::string> words = {"roar-bench-soak",      "--unknown-client", address,
                                        "--unknown-method-qps", qps,                "--seconds",
                                        secs};
      std::vector<char*> argv_child;
      for (auto& w : words) argv_child.push_back(w.data());
      argv_child.push_back(nullptr);
      pid_t child = 0;
      const int spawned =
          ::posix_spawn(&child, "/proc/self/exe", &actions, nullptr, argv_child.data(), environ);
      posix_spawn_file_actions_destroy(&actions);
      ::close(out[1]);
      std::string text;
      char buf[256];
      for (ssize_t n; (n = ::read(out[0], buf, sizeof buf)) > 0;) text.append(buf, n);
      ::close(out[0]);
      int status = 0;
      if (spawned == 0) ::waitpid(child, &status, 0);
      uint64_t calls = 0, unexpected = 0;
      std::istringstream in(text);
      if (spawned != 0 || !(in >> calls >> unexpected)) {
        std::cerr << "the unknown-method client failed\n";
        ++unknown_unexpected;
        return;
      }
      unknown_calls = calls;
      unknown_unexpected += unexpected;
    });
  }
  if (kill_every > 0) {
    threads.emplace_back([&] {
      for (auto at = start + std::chrono::duration_cast<Clock::duration>(
                                 std::chrono::duration<double>(kill_every));
           at < end; at += std::chrono::duration_cast<Clock::duration>(
                         std::chrono::duration<double>(kill_every))) {
        std::this_thread::sleep_until(at);
        const pid_t pid = PostmasterPid(data_dir);
        if (pid > 0 && ::kill(pid, SIGKILL) == 0) {
          ++kills;
          std::cerr << "killed the postmaster (pid " << pid << ")\n";
        }
      }
    });
  }
  std::vector<std::pair<double, double>> rss;  // (seconds, MiB)
  while (Clock::now() < end) {
    double t = std::chrono::duration<double>(Clock::now() - start).count();
    rss.emplace_back(t, RssMiB(server.pid()));
    std::cerr << "t=" << static_cast<int>(t) << "s reads=" << reads << " (errors " << read_errors
              << ") observations=" << writes << " (errors " << write_errors
              << ") server rss=" << rss.back().second << " MiB\n";
    std::this_thread::sleep_for(std::chrono::seconds(5));
  }
  for (auto& t : threads) t.join();
  rss.emplace_back(seconds, RssMiB(server.pid()));
  double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  // Acknowledged and lost: the request ids of acknowledged batches that the
  // database does not hold (asked once it answers again).
  size_t lost = 0;
  {
    const std::string conninfo = server.conninfo();
    for (auto deadline = Clock::now() + std::chrono::seconds(120);;) {
      try {
        pqxx::connection c(conninfo);
        pqxx::nontransaction tx(c);
        std::set<std::string> stored;
        for (const auto& r :
             tx.exec("SELECT request_id FROM roar.requests WHERE request_id LIKE 'soak-%'")) {
          stored.insert(r[0].as<std::string>());
        }
        for (uint64_t b : acked_ledger) lost += !stored.count("soak-" + std::to_string(b));
        break;
      } catch (const std::exception& e) {
        if (Clock::now() > deadline) {
          std::cerr << "roar-bench-soak: cannot count the ledger: " << e.what() << "\n";
          return 1;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
      }
    }
  }
  const double availability = 1.0 - down_seconds / elapsed;
  // Flatness: after a warm-up of a fifth of the run, the spread of RSS.
  double warm_min = 1e18, warm_max = 0;
  for (const auto& [t, mib] : rss) {
    if (t < seconds / 5) continue;
    warm_min = std::min(warm_min, mib);
    warm_max = std::max(warm_max, mib);
  }
  double growth = warm_min > 0 ? (warm_max - warm_min) / warm_min : 0;
  std::sort(write_latency.begin(), write_latency.end());
  auto quantile = [&](double q) {
    if (write_latency.empty()) return 0.0;
    return write_latency[std::min(write_latency.size() - 1,
                                  static_cast<size_t>(q * write_latency.size()))];
  };
  if (json) {
    std::cout << "{\"seconds\":" << elapsed << ",\"reads\":" << reads
              << ",\"read_errors\":" << read_errors << ",\"observations\":" << writes
              << ",\"write_errors\":" << write_errors << ",\"read_qps\":" << reads / elapsed
              << ",\"observations_per_s\":" << writes / elapsed << ",\"rss_start_mib\":" << warm_min
              << ",\"rss_max_mib\":" << warm_max << ",\"rss_growth\":" << growth
              << ",\"postmaster_kills\":" << kills << ",\"acknowledged_batches\":"
              << acked_ledger.size() << ",\"acknowledged_lost\":" << lost
              << ",\"write_availability\":" << availability
              << ",\"write_latency_p50_s\":" << quantile(0.5)
              << ",\"write_latency_p99_s\":" << quantile(0.99)
              << ",\"write_latency_max_s\":" << quantile(1.0)
              << ",\"unknown_method_calls\":" << unknown_calls
              << ",\"unknown_method_unexpected\":" << unknown_unexpected << "}\n";
  } else {
    std::cout << "| measurement | value |\n|---|---:|\n"
              << "| duration | " << elapsed << " s |\n"
              << "| reads (GetAffordances + FindSubstitutes) | " << reads << " ("
              << reads / elapsed << "/s) |\n"
              << "| read errors | " << read_errors << " |\n"
              << "| observations written | " << writes << " (" << writes / elapsed << "/s) |\n"
              << "| write errors | " << write_errors << " |\n"
              << "| Observe latency (acknowledged): p50 / p99 / max | " << quantile(0.5) * 1e3
              << " / " << quantile(0.99) * 1e3 << " / " << quantile(1.0) * 1e3 << " ms |\n"
              << "| server RSS after warm-up: min / max | " << warm_min << " / " << warm_max << " MiB |\n"
              << "| server RSS spread after warm-up | " << growth * 100 << " % |\n";
    if (kill_every > 0) {
      std::cout << "| postmaster kills (kill -9) | " << kills << " |\n"
                << "| acknowledged batches / of them lost | " << acked_ledger.size() << " / "
                << lost << " |\n"
                << "| writes available | " << availability * 100 << " % of the time |\n";
    }
    if (unknown_qps > 0) {
      std::cout << "| unknown-method calls (not UNIMPLEMENTED) | " << unknown_calls << " ("
                << unknown_unexpected << ") |\n";
    }
  }
  server.Stop();
  if (!keep_data) std::filesystem::remove_all(data_dir);
  // With kills, writes fail while the cluster restarts: what must hold is
  // that nothing acknowledged is lost and reads never fail.
  const bool ok = read_errors == 0 && lost == 0 && unknown_unexpected == 0 &&
                  (kill_every > 0 || write_errors == 0);
  return ok ? 0 : 1;
}
