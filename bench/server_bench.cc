// roar-bench-server: load generator for the read model and the write path,
// measured side by side with (a) a handler on the same server that returns a
// pre-serialised reply of the same size (the transport's ceiling) and (b) the
// same lookup done directly in PostgreSQL through libpq on the affordance view.
#include <grpcpp/generic/async_generic_service.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/support/byte_buffer.h>
#include <libpq-fe.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <map>
#include <mutex>
#include <random>
#include <thread>

#include "roar/common/args.h"
#include "roar/server/embedded_postgres.h"
#include "roar/server/server.h"
#include "roar/v1/affordance.grpc.pb.h"
#include "roar/v1/knowledge.grpc.pb.h"

namespace {

using Clock = std::chrono::steady_clock;
namespace v1 = roar::v1;

struct Config {
  int objects = 10000;
  int relations = 20;
  int columns = 200;
  int threads = 4;
  double seconds = 5;
  int scene = 50;
  int batch = 500;
  int writers = 4;
  std::string data_dir = "/tmp/roar-bench-server";
  std::string latencies;
  bool json = false;
};

struct Result {
  std::string name;
  double qps = 0;
  double cpu_us = 0;  // process CPU time (client + server) per call
  double p50_us = 0;
  double p99_us = 0;
  uint64_t errors = 0;
  size_t over_2ms = 0;  // calls slower than 2 ms
};

std::string ObjectName(int i) { return "obj" + std::to_string(i); }

Result Summarise(const std::string& name, std::vector<std::vector<double>>& per_thread,
                 double seconds, uint64_t errors) {
  std::vector<double> all;
  for (auto& v : per_thread) all.insert(all.end(), v.begin(), v.end());
  std::sort(all.begin(), all.end());
  Result r;
  r.name = name;
  r.errors = errors;
  r.qps = all.size() / seconds;
  if (!all.empty()) {
    r.p50_us = all[all.size() / 2];
    r.p99_us = all[std::min(all.size() - 1, static_cast<size_t>(all.size() * 0.99))];
    r.over_2ms = static_cast<size_t>(all.end() - std::upper_bound(all.begin(), all.end(), 2000.0));
  }
  return r;
}

// Runs `call(thread, i)` -> ok from `threads` threads for `seconds`; closed
// loop, or open loop at `rate` calls/s in total when rate > 0.
double ProcessCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

// Where --latencies writes the paced rows' calls (null: nowhere).
FILE* latencies = nullptr;

template <typename Call>
Result Load(const std::string& name, int threads, double seconds, double rate, Call call) {
  std::vector<std::vector<double>> lat(threads);
  double cpu0 = ProcessCpuSeconds();
  std::atomic<uint64_t> errors{0};
  auto start = Clock::now();
  auto end = start + std::chrono::duration<double>(seconds);
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&, t] {
      uint64_t i = 0;
      auto next = start + std::chrono::duration<double>(rate > 0 ? t / rate : 0);
      while (true) {
        if (rate > 0) {
          std::this_thread::sleep_until(next);
          next += std::chrono::duration<double>(threads / rate);
        }
        auto t0 = Clock::now();
        if (t0 >= end) break;
        bool ok = call(t, i++);
        auto t1 = Clock::now();
        if (!ok) ++errors;
        lat[t].push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
      }
    });
  }
  for (auto& th : pool) th.join();
  if (latencies != nullptr && rate > 0) {
    // Every paced call: when it was due (ms from the row's start), its latency.
    for (int t = 0; t < threads; ++t) {
      for (size_t k = 0; k < lat[t].size(); ++k) {
        std::fprintf(latencies, "%s\t%d\t%.3f\t%.1f\n", name.c_str(), t,
                     (t / rate + static_cast<double>(k) * threads / rate) * 1e3, lat[t][k]);
      }
    }
  }
  double cpu = ProcessCpuSeconds() - cpu0;
  Result r = Summarise(name, lat, seconds, errors);
  size_t calls = 0;
  for (const auto& v : lat) calls += v.size();
  r.cpu_us = calls ? cpu * 1e6 / calls : 0;
  return r;
}

// Issues a callback-API call and waits for it; every measured gRPC call goes
// through this, so that the client side costs the same for all of them.
template <typename Start>
grpc::Status CallAndWait(Start start) {
  std::mutex m;
  std::condition_variable cv;
  bool done = false;
  grpc::Status result;
  start([&](grpc::Status status) {
    std::lock_guard l(m);
    result = std::move(status);
    done = true;
    cv.notify_one();
  });
  std::unique_lock l(m);
  cv.wait(l, [&] { return done; });
  return result;
}

// The echo baseline: a unary handler answering with fixed bytes.
class EchoService {
 public:
  // `get_reply` answers /roar.bench.Echo/Get, `subs_reply` /roar.bench.Echo/Subst.
  EchoService(std::string get_reply, std::string subs_reply)
      : reply_(std::move(get_reply)), subs_reply_(std::move(subs_reply)) {}
  // Answers every call the server does not serve (ServerOptions::generic_service).
  grpc::CallbackGenericService* service() { return &service_; }

 private:
  class Reactor : public grpc::ServerGenericBidiReactor {
   public:
    Reactor(const std::string& reply) {
      grpc::Slice slice(reply);
      out_ = grpc::ByteBuffer(&slice, 1);
      StartRead(&in_);
    }
    void OnReadDone(bool ok) override {
      if (!ok) {
        Finish(grpc::Status::OK);
        return;
      }
      StartWriteAndFinish(&out_, grpc::WriteOptions(), grpc::Status::OK);
    }
    void OnDone() override { delete this; }

   private:
    grpc::ByteBuffer in_, out_;
  };
  class Service : public grpc::CallbackGenericService {
   public:
    Service(const std::string* reply, const std::string* subs) : reply_(reply), subs_(subs) {}
    grpc::ServerGenericBidiReactor* CreateReactor(
        grpc::GenericCallbackServerContext* ctx) override {
      return new Reactor(ctx->method() == "/roar.bench.Echo/Subst" ? *subs_ : *reply_);
    }
    const std::string* reply_;
    const std::string* subs_;
  };
  std::string reply_, subs_reply_;
  Service service_{&reply_, &subs_reply_};
};

// Backend pids of the database and when each last started a query.
std::map<int, std::string> QueryStarts(const std::string& conninfo) {
  std::map<int, std::string> out;
  PGconn* c = PQconnectdb(conninfo.c_str());
  PGresult* r = PQexec(c,
                       "SELECT pid, coalesce(query_start::text, '') FROM pg_stat_activity "
                       "WHERE datname = current_database() AND pid <> pg_backend_pid() "
                       "AND backend_type = 'client backend'");
  for (int i = 0; i < PQntuples(r); ++i) out[std::atoi(PQgetvalue(r, i, 0))] = PQgetvalue(r, i, 1);
  PQclear(r);
  PQfinish(c);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  Config cfg;
  roar::cli::ArgParser args(
      "roar-bench-server", "[options]",
      "Measures GetAffordances, FindSubstitutes and Observe of a real server on\n"
      "an embedded PostgreSQL, side by side with a pre-serialised echo handler\n"
      "on the same server and with libpq on the affordance view.");
  args.Option("objects", &cfg.objects, "N", "objects in the knowledge")
      .Option("relations", &cfg.relations, "N", "known relations per object")
      .Option("columns", &cfg.columns, "N", "(action, role) columns")
      .Option("threads", &cfg.threads, "N", "client threads (and libpq connections)")
      .Option("seconds", &cfg.seconds, "S", "duration of each measurement")
      .Option("scene", &cfg.scene, "N", "scene objects per FindSubstitutes")
      .Option("batch", &cfg.batch, "N", "observations per Observe while loading")
      .Option("writers", &cfg.writers, "N", "concurrent Observe clients while loading")
      .Option("data-dir", &cfg.data_dir, "DIR", "embedded cluster directory (wiped first)")
      .Option("latencies", &cfg.latencies, "FILE",
              "write each call of the 1,000 QPS rows (row, thread, ms since the row's start\n"
              "it was due, latency µs) as tab-separated lines")
      .Flag("json", &cfg.json, "print the results as JSON");
  if (auto exit_code = args.ParseMain(argc, argv)) return *exit_code;
  if (!cfg.latencies.empty()) {
    latencies = std::fopen(cfg.latencies.c_str(), "w");
    if (latencies == nullptr) {
      std::cerr << "roar-bench-server: --latencies " << cfg.latencies << ": "
                << std::strerror(errno) << "\n";
      return 2;
    }
  }
  std::error_code ec;
  std::filesystem::remove_all(cfg.data_dir, ec);

  // A reply of the size of a typical GetAffordances answer, built below once
  // the knowledge is loaded.
  auto echo = std::make_shared<std::unique_ptr<EchoService>>();
  roar::server::ServerOptions options;
  options.listen = "127.0.0.1:0";
  options.data_dir = cfg.data_dir;
  options.db_connections = static_cast<size_t>(cfg.writers);
  // Serving alone: no background training competes for the cores
  // (roar-bench-learning measures serving during training).
  options.learning.learners.clear();
  // The echo service needs the reply size first: start the server with a
  // placeholder, measure a reply, restart with the echo registered.
  std::unique_ptr<roar::server::Server> server;
  auto start_server = [&](const std::string& reply, const std::string& subs_reply) {
    // (The previous server, if any, is gone: it held the previous echo.)
    *echo = std::make_unique<EchoService>(reply, subs_reply);
    options.generic_service = (*echo)->service();
    auto s = roar::server::Server::Start(options);
    if (!s.ok()) {
      std::cerr << "roar-bench-server: " << s.status() << "\n";
      std::exit(1);
    }
    server = std::move(*s);
  };
  start_server("", "");
  auto channel = grpc::CreateChannel(server->address(), grpc::InsecureChannelCredentials());
  auto knowledge = v1::KnowledgeService::NewStub(channel);

  // Load: objects x relations observations over `columns` columns, with a
  // predicate per column, through Observe in batches (measured).
  std::cerr << "loading " << cfg.objects << " objects x " << cfg.relations << " relations...\n";
  const int roles = 5;
  const char* role_names[roles] = {"null", "with", "from", "to", "on"};
  std::vector<std::pair<std::string, std::string>> cols;
  for (int c = 0; c < cfg.columns; ++c) {
    cols.emplace_back("act" + std::to_string(c / roles), role_names[c % roles]);
  }
  std::mt19937 rng(42);
  std::vector<v1::ObserveRequest> batches;
  v1::ObserveRequest cur;
  int req_no = 0;
  for (int o = 0; o < cfg.objects; ++o) {
    std::vector<int> picked;
    while (static_cast<int>(picked.size()) < cfg.relations) {
      int c = static_cast<int>(rng() % cfg.columns);
      if (std::find(picked.begin(), picked.end(), c) == picked.end()) picked.push_back(c);
    }
    for (int c : picked) {
      auto* ob = cur.add_observations();
      ob->set_object(ObjectName(o));
      ob->set_action(cols[c].first);
      ob->set_role(cols[c].second);
      ob->set_predicate("p" + std::to_string(c));
      ob->set_score(0.5 + (rng() % 500) / 1000.0);
      ob->set_source(v1::SOURCE_IMPORT);
      if (cur.observations_size() == cfg.batch) {
        cur.set_request_id("bench-" + std::to_string(req_no++));
        batches.push_back(std::move(cur));
        cur = v1::ObserveRequest();
      }
    }
  }
  if (cur.observations_size() > 0) {
    cur.set_request_id("bench-" + std::to_string(req_no++));
    batches.push_back(std::move(cur));
  }
  std::atomic<size_t> next{0};
  std::atomic<uint64_t> observe_errors{0};
  auto t0 = Clock::now();
  std::vector<std::thread> writers;
  for (int w = 0; w < cfg.writers; ++w) {
    writers.emplace_back([&] {
      for (size_t i; (i = next++) < batches.size();) {
        grpc::ClientContext ctx;
        ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
        v1::ObserveResponse resp;
        if (!knowledge->Observe(&ctx, batches[i], &resp).ok()) ++observe_errors;
      }
    });
  }
  for (auto& w : writers) w.join();
  double load_s = std::chrono::duration<double>(Clock::now() - t0).count();
  size_t total_obs = static_cast<size_t>(cfg.objects) * cfg.relations;
  double observe_rate = total_obs / load_s;

  // Wait until the read model holds everything.
  auto affordances = v1::AffordanceService::NewStub(channel);
  auto loaded = [&] {
    grpc::ClientContext ctx;
    v1::GetAffordancesRequest req;
    req.set_object(ObjectName(cfg.objects - 1));
    v1::GetAffordancesResponse resp;
    return affordances->GetAffordances(&ctx, req, &resp).ok() &&
           resp.affordances_size() == cfg.relations;
  };
  while (!loaded()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  std::string sample;
  {
    grpc::ClientContext ctx;
    v1::GetAffordancesRequest req;
    req.set_object(ObjectName(0));
    v1::GetAffordancesResponse resp;
    affordances->GetAffordances(&ctx, req, &resp);
    resp.SerializeToString(&sample);
  }
  std::vector<std::string> names;
  for (int o = 0; o < cfg.objects; ++o) names.push_back(ObjectName(o));
  // FindSubstitutes requests: a missing object and a scene of random objects.
  std::vector<v1::FindSubstitutesRequest> subs_reqs(64);
  for (auto& r : subs_reqs) {
    r.set_missing_object(names[rng() % names.size()]);
    for (int k = 0; k < cfg.scene; ++k) r.add_scene_objects(names[rng() % names.size()]);
  }
  std::string subs_sample;
  {
    grpc::ClientContext ctx;
    v1::FindSubstitutesResponse resp;
    affordances->FindSubstitutes(&ctx, subs_reqs[0], &resp);
    resp.SerializeToString(&subs_sample);
  }
  // Restart with echo replies of those sizes (data stays in the cluster).
  server->Shutdown();
  server.reset();
  start_server(sample, subs_sample);
  channel = grpc::CreateChannel(server->address(), grpc::InsecureChannelCredentials());
  affordances = v1::AffordanceService::NewStub(channel);
  while (!loaded()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  std::string conninfo = server->db_conninfo();
  // Let the database settle after the load, so that autovacuum and a
  // checkpoint do not land in the middle of a measurement (the cluster shares
  // the machine's cores with client and server).
  {
    PGconn* c = PQconnectdb(conninfo.c_str());
    for (const char* sql : {"VACUUM ANALYZE", "CHECKPOINT"}) {
      PGresult* r = PQexec(c, sql);
      if (PQresultStatus(r) != PGRES_COMMAND_OK) {
        std::cerr << "roar-bench-server: " << sql << ": " << PQerrorMessage(c);
      }
      PQclear(r);
    }
    PQfinish(c);
  }

  // One channel per client thread, as separate robots would have.
  std::vector<std::shared_ptr<grpc::Channel>> channels;
  std::vector<std::unique_ptr<v1::AffordanceService::Stub>> stubs;
  std::vector<std::unique_ptr<grpc::GenericStub>> generic;
  for (int t = 0; t < cfg.threads; ++t) {
    grpc::ChannelArguments ca;
    ca.SetInt("roar.bench.channel", t);  // distinct channels, not a shared subchannel
    channels.push_back(
        grpc::CreateCustomChannel(server->address(), grpc::InsecureChannelCredentials(), ca));
    stubs.push_back(v1::AffordanceService::NewStub(channels.back()));
    generic.push_back(std::make_unique<grpc::GenericStub>(channels.back()));
  }
  // The transport alone: bytes in, bytes out, nothing (de)serialised at
  // either end.
  auto raw_echo_call = [&](int t, uint64_t) {
    grpc::ClientContext ctx;
    grpc::Slice s(std::string("x"));
    grpc::ByteBuffer req(&s, 1), resp;
    grpc::Status st = CallAndWait([&](auto done) {
      generic[t]->UnaryCall(&ctx, "/roar.bench.Echo/Get", grpc::StubOptions(), &req, &resp, done);
    });
    return st.ok() && resp.Length() == sample.size();
  };
  // The baseline of a call: the echo answers with a real reply's bytes and
  // the client does exactly what the generated stub does for the real call
  // (serialise the request message, parse the reply into its message), so
  // that the two differ only in the server's handler.
  auto typed_echo = [&](int t, const char* method, const google::protobuf::Message& req_msg,
                        google::protobuf::Message* resp_msg) {
    grpc::ClientContext ctx;
    std::string bytes;
    req_msg.SerializeToString(&bytes);
    grpc::Slice s(bytes);
    grpc::ByteBuffer req(&s, 1), resp;
    grpc::Status st = CallAndWait([&](auto done) {
      generic[t]->UnaryCall(&ctx, method, grpc::StubOptions(), &req, &resp, done);
    });
    grpc::Slice flat;
    return st.ok() && resp.DumpToSingleSlice(&flat).ok() &&
           resp_msg->ParseFromArray(flat.begin(), static_cast<int>(flat.size()));
  };
  auto echo_call = [&](int t, uint64_t i) {
    v1::GetAffordancesRequest req;
    req.set_object(names[(i * 7919 + t * 104729) % names.size()]);
    v1::GetAffordancesResponse resp;
    return typed_echo(t, "/roar.bench.Echo/Get", req, &resp) && resp.affordances_size() > 0;
  };
  auto get_call = [&](int t, uint64_t i) {
    grpc::ClientContext ctx;
    v1::GetAffordancesRequest req;
    req.set_object(names[(i * 7919 + t * 104729) % names.size()]);
    v1::GetAffordancesResponse resp;
    grpc::Status st =
        CallAndWait([&](auto done) { stubs[t]->async()->GetAffordances(&ctx, &req, &resp, done); });
    return st.ok() && resp.affordances_size() > 0;
  };
  // The same request bytes to an echo that answers with a reply of the
  // FindSubstitutes reply's size: the transport's ceiling for that call.
  auto echo_subs_call = [&](int t, uint64_t i) {
    v1::FindSubstitutesResponse resp;
    return typed_echo(t, "/roar.bench.Echo/Subst", subs_reqs[(i + t) % subs_reqs.size()], &resp) &&
           resp.ByteSizeLong() == subs_sample.size();
  };
  auto subs_call = [&](int t, uint64_t i) {
    grpc::ClientContext ctx;
    const v1::FindSubstitutesRequest& req = subs_reqs[(i + t) % subs_reqs.size()];
    v1::FindSubstitutesResponse resp;
    grpc::Status st = CallAndWait(
        [&](auto done) { stubs[t]->async()->FindSubstitutes(&ctx, &req, &resp, done); });
    return st.ok();
  };
  // libpq baseline: one connection per client thread, a prepared statement.
  std::vector<PGconn*> pg(cfg.threads);
  for (auto& c : pg) {
    c = PQconnectdb(conninfo.c_str());
    PQclear(PQprepare(c, "aff", "SELECT * FROM roar.affordances WHERE object = $1", 1, nullptr));
  }
  auto pq_call = [&](int t, uint64_t i) {
    const char* p[1] = {names[(i * 7919 + t * 104729) % names.size()].c_str()};
    PGresult* r = PQexecPrepared(pg[t], "aff", 1, p, nullptr, nullptr, 0);
    bool ok = PQresultStatus(r) == PGRES_TUPLES_OK && PQntuples(r) > 0;
    PQclear(r);
    return ok;
  };

  std::cerr << "measuring (" << cfg.threads << " client threads, " << cfg.seconds
            << " s each)...\n";
  // A baseline that does not answer would compare the calls with errors.
  if (!echo_call(0, 0) || !echo_subs_call(0, 0)) {
    std::cerr << "roar-bench-server: the echo baseline does not answer\n";
    return 1;
  }
  std::vector<Result> results;
  Load("warm-up", cfg.threads, 1, 0, get_call);
  results.push_back(
      Load("(a) echo of a GetAffordances reply", cfg.threads, cfg.seconds, 0, echo_call));
  auto before = QueryStarts(conninfo);
  results.push_back(Load("GetAffordances", cfg.threads, cfg.seconds, 0, get_call));
  auto after = QueryStarts(conninfo);
  results.push_back(Load("(a') echo of a FindSubstitutes reply", cfg.threads,
                         cfg.seconds, 0, echo_subs_call));
  results.push_back(Load("FindSubstitutes (" + std::to_string(cfg.scene) + "-object scene)",
                         cfg.threads, cfg.seconds, 0, subs_call));
  results.push_back(Load("(b) libpq, affordance view", cfg.threads, cfg.seconds, 0, pq_call));
  // The transport's own tail at that rate, for reference: on a shared
  // machine a p99 is as much the scheduler's as the server's.
  results.push_back(Load("(a) echo at 1,000 QPS", cfg.threads, cfg.seconds, 1000, echo_call));
  results.push_back(Load("GetAffordances at 1,000 QPS", cfg.threads, cfg.seconds, 1000, get_call));
  results.push_back(
      Load("FindSubstitutes at 1,000 QPS", cfg.threads, cfg.seconds, 1000, subs_call));
  results.push_back(Load("transport alone: (a) without the client's (de)serialisation",
                         cfg.threads, cfg.seconds, 0, raw_echo_call));
  if (latencies != nullptr) std::fclose(latencies);
  for (auto* c : pg) PQfinish(c);
  // The server's backends (read model and pool) must not have run a query
  // during the GetAffordances run.
  size_t server_queries = 0;
  for (const auto& [pid, started] : before) {
    auto it = after.find(pid);
    if (it != after.end() && it->second != started) ++server_queries;
  }

  // Each call is compared with the echo of its own message sizes.
  double echo_qps = results[0].qps;
  double echo_subs_qps = results[2].qps;
  auto baseline = [&](const Result& r) {
    return r.name.rfind("FindSubstitutes", 0) == 0 ? echo_subs_qps : echo_qps;
  };
  auto baseline_cpu = [&](const Result& r) {
    return r.name.rfind("FindSubstitutes", 0) == 0 ? results[2].cpu_us : results[0].cpu_us;
  };
  if (cfg.json) {
    std::cout << "{\"observe_per_s\":" << observe_rate << ",\"observe_errors\":" << observe_errors
              << ",\"server_backends_queried_during_reads\":" << server_queries << ",\"results\":[";
    for (size_t i = 0; i < results.size(); ++i) {
      const auto& r = results[i];
      std::cout << (i ? "," : "") << "{\"name\":\"" << r.name << "\",\"qps\":" << r.qps
                << ",\"p50_us\":" << r.p50_us << ",\"p99_us\":" << r.p99_us
                << ",\"vs_echo\":" << r.qps / baseline(r) << ",\"cpu_us_per_call\":" << r.cpu_us
                << ",\"echo_cpu_over_cpu\":" << baseline_cpu(r) / r.cpu_us
                << ",\"calls_over_2ms\":" << r.over_2ms << ",\"errors\":" << r.errors << "}";
    }
    std::cout << "]}\n";
    return 0;
  }
  std::printf(
      "knowledge: %d objects x %d relations over %d columns; reply %zu bytes; %d client "
      "threads\n\n",
      cfg.objects, cfg.relations, cfg.columns, sample.size(), cfg.threads);
  std::printf(
      "| measurement | QPS | vs its echo | CPU µs/call | echo CPU ÷ CPU | p50 µs | p99 µs | calls "
      "> 2 ms | errors |\n"
      "|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const auto& r : results) {
    std::printf("| %s | %.0f | %.2f | %.0f | %.2f | %.0f | %.0f | %zu | %llu |\n", r.name.c_str(),
                r.qps, r.qps / baseline(r), r.cpu_us, baseline_cpu(r) / r.cpu_us, r.p50_us,
                r.p99_us, r.over_2ms, static_cast<unsigned long long>(r.errors));
  }
  std::printf(
      "\nObserve: %zu observations in batches of %d from %d clients: %.0f observations/s (%llu "
      "errors)\n",
      total_obs, cfg.batch, cfg.writers, observe_rate,
      static_cast<unsigned long long>(observe_errors));
  std::printf("server backends that ran a query during the GetAffordances run: %zu of %zu\n",
              server_queries, before.size());
  return 0;
}
