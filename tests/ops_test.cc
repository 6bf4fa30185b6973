// Operations: a real Prometheus server, started here on loopback, scrapes a
// short `ddq train` through the run's endpoints.json (a file_sd list); its query API shows the
// learner's update counter rising, and promtool passes every endpoint's page. The run writes
// metrics.jsonl, progress.csv and curve.png as it goes, and each child's log in logs/, while the
// console shows progress lines only. Domain 141 is this file's.
#include <gtest/gtest.h>
#include <httplib.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "proc_util.h"

namespace ddq {
namespace {

namespace fs = std::filesystem;
using testing::DdqBinary;
using testing::Proc;
using testing::ReadFile;

// A port nothing listens on now (the kernel's pick; released for the server to take).
int FreePort() {
  const int s = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(s, reinterpret_cast<sockaddr*>(&a), sizeof(a));
  socklen_t n = sizeof(a);
  getsockname(s, reinterpret_cast<sockaddr*>(&a), &n);
  close(s);
  return ntohs(a.sin_port);
}

// name -> url of every target in an endpoints.json (empty while it is not there).
std::map<std::string, std::string> Endpoints(const std::string& file) {
  std::map<std::string, std::string> out;
  try {
    for (const auto& g : nlohmann::json::parse(ReadFile(file)))
      out[g["labels"]["name"].get<std::string>()] = g["labels"]["url"].get<std::string>();
  } catch (const std::exception&) {
  }
  return out;
}

// GET of an http://127.0.0.1:PORT/path URL; "" on failure.
std::string Fetch(const std::string& url) {
  const size_t host = url.find("://") + 3, path = url.find('/', host);
  const std::string hp = url.substr(host, path - host);
  httplib::Client http(hp.substr(0, hp.find(':')), std::stoi(hp.substr(hp.find(':') + 1)));
  http.set_connection_timeout(2);
  const auto r = http.Get(url.substr(path));
  return r && r->status == 200 ? r->body : "";
}

// The value of the first series of an instant query, or -1 when there is none yet.
double Query(int port, const std::string& promql, nlohmann::json* raw = nullptr) {
  httplib::Client http("127.0.0.1", port);
  const auto r = http.Get("/api/v1/query", httplib::Params{{"query", promql}}, httplib::Headers{});
  if (!r || r->status != 200) return -1;
  const auto j = nlohmann::json::parse(r->body);
  if (raw) *raw = j;
  const nlohmann::json& result = j["data"]["result"];
  if (result.empty()) return -1;
  return std::stod(result[0]["value"][1].get<std::string>());
}

int PromtoolCheck(const std::string& page, const std::string& dir, std::string* output) {
  const std::string in = dir + "/page.txt", out = dir + "/promtool.txt";
  std::ofstream(in) << page;
  const int rc = testing::Sh("promtool check metrics < " + in + " > " + out + " 2>&1");
  *output = ReadFile(out);
  return rc;
}

TEST(Ops, PrometheusScrapesARunThroughItsEndpointsFile) {
  if (testing::Sh("command -v prometheus >/dev/null && command -v promtool >/dev/null") != 0)
    GTEST_SKIP() << "prometheus and promtool are not on PATH (scripts/setup installs Debian's "
                    "prometheus)";
  const std::string d = testing::FreshDir("ops", "prometheus");
  const std::string out = d + "/run";
  Proc train({DdqBinary(), "train", "--out", out, "--actors", "1", "--set", "dds.domain=141",
              "run.arenas=4", "learner.learning_starts=500", "learner.planning_steps=1",
              "train.episodes=100000000", "train.eval_interval=100", "train.eval_episodes=5",
              "train.progress_seconds=1"},
             d + "/t.out", d + "/t.err");
  const std::string endpoints = out + "/endpoints.json";
  std::map<std::string, std::string> eps;
  for (int k = 0; k < 1200 && (eps = Endpoints(endpoints)).size() < 4 && train.running(); ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_EQ(eps.size(), 4u) << "endpoints.json: " << ReadFile(endpoints) << "\n" << train.err();
  ASSERT_TRUE(eps.count("learner") && eps.count("actor-0") && eps.count("model-server") &&
              eps.count("launcher"));

  // promtool's lint on every endpoint's page.
  for (const auto& [name, url] : eps) {
    std::string page;
    for (int k = 0; k < 100 && page.find("# TYPE") == std::string::npos; ++k) {
      page = Fetch(url);
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ASSERT_NE(page.find("# TYPE"), std::string::npos) << name << " at " << url << ": " << page;
    std::string lint;
    EXPECT_EQ(PromtoolCheck(page, d, &lint), 0) << name << ": " << lint << "\n" << page;
  }

  const int port = FreePort();
  std::ofstream(d + "/prometheus.yml") << "global:\n  scrape_interval: 1s\n"
                                          "scrape_configs:\n  - job_name: ddq\n"
                                          "    file_sd_configs:\n      - files: ['"
                                       << endpoints << "']\n        refresh_interval: 1s\n";
  Proc prometheus(
      {"prometheus", "--config.file=" + d + "/prometheus.yml", "--storage.tsdb.path=" + d + "/tsdb",
       "--web.listen-address=127.0.0.1:" + std::to_string(port)},
      d + "/p.out", d + "/p.err");
  // The learner's update counter, as Prometheus stored it, twice, and rising.
  const std::string updates = "ddq_learner_q_updates_total{name=\"learner\"}";
  double first = -1;
  for (int k = 0; k < 600 && first <= 0; ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    first = Query(port, updates);
  }
  ASSERT_GT(first, 0) << "Prometheus never stored the learner's updates\n"
                      << ReadFile(d + "/p.err") << "\n"
                      << train.err();
  double later = first;
  for (int k = 0; k < 600 && later <= first; ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    later = Query(port, updates);
  }
  EXPECT_GT(later, first);
  // Every process of the run is a target that is up, the actor's steps among the series.
  nlohmann::json up;
  for (int k = 0; k < 100 && Query(port, "sum(up{job=\"ddq\"})") < 4; ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(Query(port, "sum(up{job=\"ddq\"})", &up), 4) << up.dump();
  EXPECT_GT(Query(port, "ddq_actor_steps_total{name=\"actor-0\"}"), 0);
  // The launcher's page: its children's restarts (none here).
  EXPECT_EQ(Query(port, "ddq_train_restarts_total{child=\"actor 0\"}"), 0);
  EXPECT_EQ(Query(port, "ddq_train_children_running"), 3);
  EXPECT_GE(Query(port, "ddq_model_server_requests_total"), 0);
  ::testing::Test::RecordProperty("prometheus_updates_first", std::to_string(first));
  ::testing::Test::RecordProperty("prometheus_updates_later", std::to_string(later));

  // What the run writes as it goes, before it ends.
  for (int k = 0; k < 600 && !fs::exists(out + "/curve.png"); ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_TRUE(fs::exists(out + "/curve.png")) << "no curve.png after the first evaluation";
  const std::string jsonl = ReadFile(out + "/metrics.jsonl");
  ASSERT_FALSE(jsonl.empty());
  const auto row = nlohmann::json::parse(jsonl.substr(0, jsonl.find('\n')));
  EXPECT_TRUE(row.contains("q_updates") && row.contains("q_loss") && row.contains("replay_size"))
      << row.dump();
  const std::string csv = ReadFile(out + "/progress.csv");
  EXPECT_EQ(csv.rfind("wall_seconds,state,episodes,", 0), 0u) << csv;
  EXPECT_GE(std::count(csv.begin(), csv.end(), '\n'), 3) << csv;

  train.Signal(SIGINT);
  ASSERT_TRUE(train.Wait(120)) << train.err();
  EXPECT_EQ(train.exit_code(), 130) << train.err();
  prometheus.Signal(SIGTERM);
  EXPECT_TRUE(prometheus.Wait(30));
  // Each process unlisted itself as it ended.
  EXPECT_TRUE(Endpoints(endpoints).empty()) << ReadFile(endpoints);

  // Logs: each child's own file; the console has the launcher's lines and no child's.
  const std::string learner_log = ReadFile(out + "/logs/learner.log");
  EXPECT_NE(learner_log.find("learner: run '"), std::string::npos) << learner_log;
  EXPECT_NE(learner_log.find("learner: metrics at http://127.0.0.1:"), std::string::npos);
  EXPECT_TRUE(fs::exists(out + "/logs/actor-0.log"));
  const std::string console = train.err();
  EXPECT_NE(console.find("train: episode "), std::string::npos) << console;
  EXPECT_EQ(console.find("learner: "), std::string::npos) << console;
  EXPECT_EQ(console.find("actor 0: "), std::string::npos) << console;
  fs::remove_all(d);
}

// SPDLOG_LEVEL sets the level of a process's log (DDQ_LOG_FILE, as `ddq train` sets for its
// children).
TEST(Ops, SpdlogLevelSetsTheLogLevel) {
  const std::string d = testing::FreshDir("ops", "level");
  const auto run = [&](const std::string& level, const std::string& log) {
    return testing::Sh("SPDLOG_LEVEL=" + level + " DDQ_LOG_FILE=" + log + " " + DdqBinary() +
                       " config --set run.seed=3 > /dev/null 2>&1");
  };
  ASSERT_EQ(run("debug", d + "/debug.log"), 0);
  ASSERT_EQ(run("info", d + "/info.log"), 0);
  // At debug the program's first line names its version and command line; at info it is not
  // there.
  const std::string debug = ReadFile(d + "/debug.log");
  EXPECT_NE(debug.find("[debug] ddq "), std::string::npos) << debug;
  EXPECT_NE(debug.find("config --set run.seed=3"), std::string::npos) << debug;
  EXPECT_EQ(ReadFile(d + "/info.log").find("[debug]"), std::string::npos);
  // A bad log path is an error naming it, not a run without a log.
  EXPECT_EQ(testing::Sh("DDQ_LOG_FILE=/proc/no/such/dir/x.log " + DdqBinary() +
                        " config > /dev/null 2> " + d + "/bad.err"),
            1);
  EXPECT_NE(ReadFile(d + "/bad.err").find("/proc/no/such/dir/x.log"), std::string::npos);
  fs::remove_all(d);
}

}  // namespace
}  // namespace ddq
