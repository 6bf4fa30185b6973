// A learner group in the service, as real processes (docs/SCALING.md, "The learner group"):
// `ddq train --learners 2` runs two learners over Open MPI with actors on both; a member killed
// with -9 stops the group, whose survivor writes a checkpoint, and the restarted group resumes
// from it; a group's run resumes as one learner with both shards; and a group across two hosts
// (network namespaces), with an actor on each. Domains 195 and 197-199 are this file's.
#include <gtest/gtest.h>

#include <csignal>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>

#include "netns_util.h"
#include "proc_util.h"

namespace ddq {
namespace {

namespace fs = std::filesystem;
using testing::Cat;
using testing::DdqBinary;
using testing::Proc;
using testing::VethPair;

std::vector<std::string> TrainCmd(const std::string& out, int domain, int learners, int actors,
                                  const std::vector<std::string>& more) {
  std::vector<std::string> cmd = {DdqBinary(),
                                  "train",
                                  "--out",
                                  out,
                                  "--learners",
                                  std::to_string(learners),
                                  "--actors",
                                  std::to_string(actors),
                                  "--no-model-server",
                                  "--json",
                                  "--set",
                                  "dds.domain=" + std::to_string(domain),
                                  "run.arenas=4",
                                  "learner.learning_starts=500",
                                  "learner.planning_steps=1",
                                  "train.eval_episodes=10",
                                  "train.progress_seconds=1",
                                  "service.metrics_host="};
  cmd.insert(cmd.end(), more.begin(), more.end());
  return cmd;
}

// The words of `line` (split at spaces: no word here has one).
std::vector<std::string> Words(const std::string& line) {
  std::vector<std::string> words;
  std::istringstream in(line);
  for (std::string w; in >> w;) words.push_back(w);
  return words;
}

// Every log file of the run's learner(s), in one string.
std::string LearnerLogs(const std::string& out) {
  std::string all;
  for (const auto& f : fs::directory_iterator(out + "/logs"))
    if (f.path().filename().string().rfind("learner", 0) == 0)
      all += testing::ReadFile(f.path().string());
  return all;
}

int Checkpoints(const std::string& dir) {
  int n = 0;
  std::error_code ec;
  for (const auto& f : fs::directory_iterator(dir, ec)) n += f.path().extension() == ".ddq";
  return n;
}

// The pid of the group member `rank` whose command line names `out`, or -1.
pid_t Member(const std::string& out, int rank) {
  for (pid_t p : testing::PidsWhoseCommandLine([&](const std::string& cmd) {
         return cmd.find(" learner ") != std::string::npos && cmd.find(out) != std::string::npos &&
                cmd.find("mpirun") == std::string::npos;
       })) {
    const std::string env = testing::ReadFile("/proc/" + std::to_string(p) + "/environ");
    if (env.find(std::string("OMPI_COMM_WORLD_RANK=") + std::to_string(rank) + '\0') !=
        std::string::npos)
      return p;
  }
  return -1;
}

TEST(LearnerGroupService, TwoLearnersTrainARunToItsBudgetWithActorsOnBoth) {
  const std::string d = testing::FreshDir("group", "budget"), out = d + "/run";
  Proc train(TrainCmd(out, 197, 2, 2, {"train.episodes=2000", "train.eval_interval=1000"}),
             d + "/t.out", d + "/t.err");
  ASSERT_TRUE(train.Wait(300));
  ASSERT_EQ(train.exit_code(), 0) << train.err();
  const auto j = nlohmann::json::parse(train.out());
  EXPECT_EQ(j["episodes"], 2000);
  EXPECT_EQ(j["state"], "finished");
  EXPECT_EQ(j["actors_seen"], 2);  // member 0 counts every actor's episodes
  EXPECT_EQ(j["batches_stale"], 0);
  EXPECT_GT(j["q_updates"].get<uint64_t>(), 1000u);
  const std::string logs = LearnerLogs(out);
  EXPECT_NE(logs.find("member 0 of a group of 2"), std::string::npos) << logs;
  EXPECT_NE(logs.find("member 1 of a group of 2"), std::string::npos) << logs;
  EXPECT_NE(logs.find("ddq/transitions.m1"), std::string::npos);
  EXPECT_EQ(logs.find("differ"), std::string::npos) << logs;  // the hash checks agreed
  // Both members checkpoint at the same moments; only member 0 writes the results.
  EXPECT_GT(Checkpoints(out + "/checkpoints"), 0);
  EXPECT_EQ(Checkpoints(out + "/member-1/checkpoints"), Checkpoints(out + "/checkpoints"));
  EXPECT_TRUE(fs::exists(out + "/final.ddq"));
  EXPECT_FALSE(fs::exists(out + "/member-1/final.ddq"));
  fs::remove_all(d);
}

TEST(LearnerGroupService, AKilledMemberStopsTheGroupWhichResumesFromTheSurvivorsCheckpoint) {
  const std::string d = testing::FreshDir("group", "kill"), out = d + "/run";
  Proc train(TrainCmd(out, 198, 2, 2,
                      {"train.episodes=400000", "train.eval_interval=1000",
                       "service.checkpoint_seconds=600"}),
             d + "/t.out", d + "/t.err");
  // The group past its first eval point (and first checkpoint).
  const auto t0 = std::chrono::steady_clock::now();
  const auto waited = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  while (Checkpoints(out + "/member-1/checkpoints") == 0 && waited() < 240) {
    ASSERT_TRUE(train.running()) << train.err();
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  std::this_thread::sleep_for(std::chrono::seconds(2));  // and some way past it
  const pid_t victim = Member(out, 1);
  ASSERT_GT(victim, 0) << "no group member 1 found";
  ASSERT_EQ(kill(victim, SIGKILL), 0);
  // mpirun signals the survivor, which gives up its collective and writes its checkpoint; ddq
  // train restarts the group with --resume, which picks that checkpoint.
  std::string logs;
  const std::regex resumed("resumed from [^ ]+ at episode ([0-9]+)");
  std::smatch m;
  while (waited() < 360) {
    logs = LearnerLogs(out);
    if (std::regex_search(logs, m, resumed) &&
        logs.find("member 1 of 2: resumed") != std::string::npos)
      break;
    ASSERT_TRUE(train.running()) << train.err();
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
  ASSERT_TRUE(std::regex_search(logs, m, resumed)) << logs;
  const std::string resumed_at = m[1].str();
  EXPECT_NE(logs.find("member 1 of 2: resumed"), std::string::npos) << logs;
  // Both members resumed from the survivor's checkpoint, written when the group stopped.
  std::smatch w;
  ASSERT_TRUE(
      std::regex_search(logs, w, std::regex("member 0: checkpoint written at episode ([0-9]+)")))
      << logs;
  EXPECT_EQ(resumed_at, w[1].str()) << logs;
  train.Signal(SIGINT);
  ASSERT_TRUE(train.Wait(120));
  EXPECT_NE(train.exit_code(), 0);  // stopped before the budget
  const auto j = nlohmann::json::parse(train.out());
  EXPECT_EQ(j["restarts"]["learner"], 1) << train.out();
  fs::remove_all(d);
}

TEST(LearnerGroupService, AGroupsRunResumesAsOneLearnerWithBothShardsAndThenWithItsOwn) {
  const std::string d = testing::FreshDir("group", "shrink"), out = d + "/run";
  {
    Proc two(TrainCmd(out, 199, 2, 2, {"train.episodes=1500", "train.eval_interval=500"}),
             d + "/t2.out", d + "/t2.err");
    ASSERT_TRUE(two.Wait(300));
    ASSERT_EQ(two.exit_code(), 0) << two.err();
  }
  Proc one(TrainCmd(out, 199, 1, 1, {"train.episodes=2500", "train.eval_interval=500"}),
           d + "/t1.out", d + "/t1.err");
  ASSERT_TRUE(one.Wait(300));
  ASSERT_EQ(one.exit_code(), 0) << one.err();
  EXPECT_EQ(nlohmann::json::parse(one.out())["episodes"], 2500);
  const std::string logs = LearnerLogs(out);
  EXPECT_NE(logs.find("member 0 of 1: resumed from"), std::string::npos) << logs;
  EXPECT_NE(logs.find("replay shards of old members 0, 1"), std::string::npos) << logs;
  // The one learner's checkpoints now hold both shards: its own resume takes them from there,
  // and leaves member 1's old folder out instead of adding its shard a second time.
  Proc again(TrainCmd(out, 199, 1, 1, {"train.episodes=3000", "train.eval_interval=500"}),
             d + "/t3.out", d + "/t3.err");
  ASSERT_TRUE(again.Wait(300));
  ASSERT_EQ(again.exit_code(), 0) << again.err();
  const std::string logs3 = LearnerLogs(out);
  EXPECT_NE(logs3.find("replay shards of old members 0 ("), std::string::npos) << logs3;
  EXPECT_NE(logs3.find("member-1 and beyond are a larger group's folders"), std::string::npos)
      << logs3;
  fs::remove_all(d);
}

// Two hosts: network namespaces joined by a veth pair, 198.51.100.1 and .2. mpirun, in the first,
// starts member 0 there and member 1 in the second through tests/netns_rsh_agent.sh (Open MPI's
// rsh agent, in place of ssh), one command line per host (each names its own dds.interfaces).
// The all-reduces can only take Open MPI's TCP across the link (btl self,tcp on
// 198.51.100.0/24), and DDS runs the secure cluster profile without shared memory, so member 0's
// weights reach the second host's actor, and that actor's episodes reach member 0, over the link.
TEST(LearnerGroupNetns, AGroupAcrossTwoHostsWithAnActorOnEachTrainsOneRun) {
  const testing::VethPair net("GH");
  if (!net.made) GTEST_SKIP() << net.why;
  ASSERT_TRUE(net.set_up);
  const std::string d = testing::FreshDir("group", "netns"), pki = d + "/pki";
  constexpr int kDomain = 195;
  ASSERT_EQ(testing::Sh(DdqBinary() + " pki init " + pki + " --training-domain " +
                        std::to_string(kDomain) + " > " + d + "/pki.log 2>&1"),
            0)
      << testing::ReadFile(d + "/pki.log");
  const std::string ip[2] = {"198.51.100.1", "198.51.100.2"};
  // One host's settings: the secure cluster profile on its own address, without shared memory.
  const auto sets = [&](int host, const std::string& role) {
    const std::vector<std::string> kv = {"dds.domain=" + std::to_string(kDomain),
                                         "dds.profile=cluster",
                                         "dds.shared_memory=false",
                                         "dds.interfaces=" + ip[host],
                                         "dds.initial_peers=" + ip[0] + "," + ip[1],
                                         "dds.security_dir=" + pki,
                                         "dds.security_role=" + role,
                                         "service.actors=2",
                                         "run.arenas=4",
                                         "learner.learning_starts=500",
                                         "learner.planning_steps=1",
                                         "train.eval_episodes=10",
                                         "train.episodes=2000",
                                         "train.eval_interval=1000",
                                         "service.metrics_host="};
    std::vector<std::string> s;
    for (const std::string& one : kv) s.insert(s.end(), {"--set", one});
    return s;
  };
  const auto member = [&](int host) {
    return Cat(Words("-np 1 --host " + ip[host] + " " + DdqBinary() +
                     " learner --group-size 2 --out " + d + "/out --json"),
               sets(host, "learner"));
  };
  const std::vector<std::string> mpirun =
      Cat(Cat(Words("mpirun --mca plm_rsh_agent " + std::string(DDQ_SOURCE_DIR) +
                    "/tests/netns_rsh_agent.sh --mca btl self,tcp"
                    " --mca btl_tcp_if_include 198.51.100.0/24"
                    " --mca oob_tcp_if_include 198.51.100.0/24"
                    " --mca odls_base_sigkill_timeout 10 --bind-to none"),
              Cat(member(0), {":"})),
          member(1));
  ::setenv("DDQ_NETNS_HOSTS", (ip[1] + "=" + net.b + ":ddq-host-b").c_str(), 1);
  ::setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 1);
  ::setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 1);
  const auto actor = [&](int host) {
    return testing::InNetns(host == 0 ? net.a : net.b,
                            Cat(Words(DdqBinary() + " actor --id " + std::to_string(host) +
                                      " --actors 2 --learners 2 --json"),
                                sets(host, "actor")));
  };
  const uint64_t sent_before = VethPair::Counter(net.b, net.vb, "tx_bytes");
  Proc group(testing::InNetns(net.a, mpirun), d + "/group.out", d + "/group.err");
  Proc a0(actor(0), d + "/a0.out", d + "/a0.err"), a1(actor(1), d + "/a1.out", d + "/a1.err");
  ASSERT_TRUE(group.Wait(300)) << group.err();
  ASSERT_EQ(group.exit_code(), 0) << group.err();
  ASSERT_TRUE(a0.Wait(60) && a1.Wait(60));
  const uint64_t sent = VethPair::Counter(net.b, net.vb, "tx_bytes") - sent_before;

  const auto j = nlohmann::json::parse(group.out());  // member 0's alone: the others print none
  EXPECT_EQ(j["episodes"], 2000);
  EXPECT_EQ(j["state"], "finished");
  EXPECT_EQ(j["actors_seen"], 2);  // the second host's episodes reached member 0
  const uint64_t q_updates = j["q_updates"];
  EXPECT_GT(q_updates, 1000u);
  const std::string logs = group.err();
  EXPECT_NE(logs.find("member 1 of a group of 2"), std::string::npos) << logs;
  EXPECT_EQ(logs.find("differ"), std::string::npos) << logs;  // the hash checks agreed
  EXPECT_GT(Checkpoints(d + "/out/checkpoints"), 0);
  EXPECT_EQ(Checkpoints(d + "/out/member-1/checkpoints"), Checkpoints(d + "/out/checkpoints"));
  // Member 1 sent its gradients over the link: at least half the Q network's (7,249 floats,
  // docs/SCALING.md) for every Q update.
  EXPECT_GT(sent, q_updates * 7249 / 2 * sizeof(float)) << sent << " bytes for " << q_updates;
  for (Proc* a : {&a0, &a1}) {
    EXPECT_EQ(a->exit_code(), 0) << a->err();
    const auto aj = nlohmann::json::parse(a->out());
    EXPECT_TRUE(aj["learner_finished"].get<bool>()) << a->out();
    EXPECT_GT(aj["weights_received"].get<int>(), 0) << a->out();  // member 0's, from either host
    EXPECT_GT(aj["batches_sent"].get<int>(), 0) << a->out();
  }
  fs::remove_all(d);
}

}  // namespace
}  // namespace ddq
