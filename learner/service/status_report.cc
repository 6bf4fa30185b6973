#include "learner/service/status_report.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <filesystem>

#include "core/dds/wire_check.h"
#include "core/metrics/metrics.h"
#include "core/task/metrics.h"
#include "training.h"

namespace ddq {

nlohmann::json LearnerStatusJson(const wire::LearnerStatus& s) {
  nlohmann::json j = {{"state", LearnerStateName(s.state())},
                      {"run_id", s.run_id().to_string()},
                      {"policy_version", s.policy_version()},
                      {"episodes", s.episodes()},
                      {"episode_budget", s.episode_budget()},
                      {"transitions_inserted", s.transitions_inserted()},
                      {"batches_received", s.batches_received()},
                      {"batches_invalid", s.batches_invalid()},
                      {"batches_stale", s.batches_stale()},
                      {"batches_lost", s.batches_lost()},
                      {"batches_foreign", s.batches_foreign()},
                      {"episodes_foreign", s.episodes_foreign()},
                      {"actors_duplicate", s.actors_duplicate()},
                      {"q_updates", s.q_updates()},
                      {"planning_updates", s.planning_updates()},
                      {"model_updates", s.model_updates()},
                      {"inserts_per_second", s.inserts_per_second()},
                      {"updates_per_second", s.updates_per_second()},
                      {"samples_per_insert", s.samples_per_insert()},
                      {"policy_lag_mean", s.policy_lag_mean()},
                      {"policy_lag_max", s.policy_lag_max()},
                      {"q_loss", s.q_loss()},
                      {"model_loss", s.model_loss()},
                      {"mean_reward", s.mean_reward()},
                      {"achievement_rate", s.achievement_rate()},
                      {"wall_seconds", s.wall_seconds()},
                      {"actors_seen", s.actors_seen()}};
  if (s.eval_episode() > 0) {
    nlohmann::json eval = {{"episode", s.eval_episode()}};
    const auto& fields = EvalMetricFields();
    for (size_t k = 0; k < std::min(fields.size(), s.eval_metrics().size()); ++k)
      eval[fields[k].name] = s.eval_metrics()[k];
    j["eval"] = eval;
  }
  return j;
}

double StatusEvalMetric(const wire::LearnerStatus& s, const std::string& name) {
  const auto& fields = EvalMetricFields();
  for (size_t k = 0; k < std::min(fields.size(), s.eval_metrics().size()); ++k)
    if (name == fields[k].name) return s.eval_metrics()[k];
  return 0.0;
}

std::string LearnerMetricsPage(const wire::LearnerStatus& s, const LearnerGauges& g) {
  metrics::MetricsText m;
  const auto c = [&](const char* name, const char* help, double v) { m.Counter(name, help, v); };
  const auto gauge = [&](const char* name, const char* help, double v) { m.Gauge(name, help, v); };
  for (const wire::LearnerState st : {wire::LEARNER_WARMUP, wire::LEARNER_TRAINING,
                                      wire::LEARNER_FINISHED, wire::LEARNER_STOPPING})
    m.Gauge("ddq_learner_state", "1 for the learner's state, 0 for the others.",
            s.state() == st ? 1 : 0, {{"state", LearnerStateName(st)}});
  c("ddq_learner_episodes_total", "Episodes the actors reported and the learner counted.",
    double(s.episodes()));
  gauge("ddq_learner_episode_budget", "The run's episode budget.", double(s.episode_budget()));
  c("ddq_learner_transitions_inserted_total", "Transitions inserted into the replay.",
    double(s.transitions_inserted()));
  c("ddq_learner_batches_received_total", "Transition batches received.",
    double(s.batches_received()));
  const std::pair<const char*, uint64_t> drops[] = {{"invalid", s.batches_invalid()},
                                                    {"stale", s.batches_stale()},
                                                    {"lost", s.batches_lost()},
                                                    {"foreign", s.batches_foreign()}};
  for (const auto& [reason, n] : drops)
    m.Counter("ddq_learner_batches_dropped_total",
              "Transition batches not trained on, by reason: invalid (failed validation), stale "
              "(policy lag over service.max_policy_lag), lost (sequence gaps), foreign (another "
              "run's or actor id).",
              double(n), {{"reason", reason}});
  c("ddq_learner_episodes_foreign_total", "Episode reports of another run, ignored.",
    double(s.episodes_foreign()));
  gauge("ddq_learner_actors_duplicate", "Actor ids that two live processes publish under.",
        double(s.actors_duplicate()));
  c("ddq_learner_q_updates_total", "Q-network updates (direct and planning).",
    double(s.q_updates()));
  c("ddq_learner_planning_updates_total", "Q updates on imagined (Dyna) batches.",
    double(s.planning_updates()));
  c("ddq_learner_model_updates_total", "World-model updates.", double(s.model_updates()));
  c("ddq_learner_learn_calls_total", "Learn calls by this process.", double(s.learn_calls()));
  gauge("ddq_learner_env_steps_per_second",
        "Decision steps of all robots per second, as inserted (one transition each).",
        s.inserts_per_second());
  gauge("ddq_learner_inserts_per_second", "Transitions inserted per second.",
        s.inserts_per_second());
  gauge("ddq_learner_updates_per_second", "Q updates per second.", s.updates_per_second());
  gauge("ddq_learner_samples_per_insert", "Q samples per inserted transition, achieved.",
        s.samples_per_insert());
  gauge("ddq_learner_policy_lag_mean", "Mean policy lag of trained batches, in Q updates.",
        s.policy_lag_mean());
  gauge("ddq_learner_policy_lag_max", "Largest policy lag of a trained batch, in Q updates.",
        double(s.policy_lag_max()));
  gauge("ddq_learner_policy_version", "Newest published weights version.",
        double(s.policy_version()));
  gauge("ddq_learner_q_loss", "Huber loss of the newest direct Q update.", s.q_loss());
  gauge("ddq_learner_plan_loss", "Huber loss of the newest planning Q update.", g.plan_loss);
  gauge("ddq_learner_model_transition_nll",
        "Negative log-likelihood of the newest transition-model update.", s.model_loss());
  gauge("ddq_learner_model_reward_mse", "Mean squared error of the newest reward-model update.",
        g.reward_model_loss);
  gauge("ddq_learner_mean_reward", "Moving average of the episodes' total reward.",
        s.mean_reward());
  gauge("ddq_learner_achievement_rate", "Moving average of formation achievement.",
        s.achievement_rate());
  gauge("ddq_learner_replay_size", "Real transitions in the replay.", double(g.replay_size));
  gauge("ddq_learner_replay_capacity", "The replay's capacity.", double(g.replay_capacity));
  gauge("ddq_learner_checkpoint_age_seconds",
        "Seconds since this process wrote a checkpoint (-1: none yet).", g.checkpoint_age_seconds);
  m.Counter("ddq_learner_write_failures_total",
            "Checkpoints and eval snapshots this process could not write (a full disk); "
            "training went on.",
            double(g.write_failures));
  gauge("ddq_learner_actors_seen", "Actors heard from.", double(s.actors_seen()));
  gauge("ddq_learner_wall_seconds", "Training wall time, across resumes.", s.wall_seconds());
  gauge("ddq_learner_eval_episode", "Episode of the newest evaluation (0: none yet).",
        double(s.eval_episode()));
  const auto& fields = EvalMetricFields();
  for (size_t k = 0; k < std::min(fields.size(), s.eval_metrics().size()); ++k)
    m.Gauge("ddq_learner_eval", "The newest evaluation's metrics, by name.", s.eval_metrics()[k],
            {{"metric", fields[k].name}});
  return m.str();
}

const char* ProgressFiles::CsvHeader() {
  return "wall_seconds,state,episodes,transitions_inserted,q_updates,inserts_per_second,"
         "updates_per_second,samples_per_insert,policy_lag_mean,mean_reward,achievement_rate,"
         "q_loss,model_loss,replay_size,eval_episode,eval_achievement_rate,eval_mean_reward\n";
}

ProgressFiles::ProgressFiles(const std::string& dir) : dir_(dir) {
  std::filesystem::create_directories(dir);
  const std::string csv = dir + "/progress.csv";
  std::error_code ec;
  const bool fresh = !std::filesystem::exists(csv, ec) || std::filesystem::file_size(csv, ec) == 0;
  jsonl_.open(dir + "/metrics.jsonl", std::ios::app);
  csv_.open(csv, std::ios::app);
  if (fresh) csv_ << CsvHeader() << std::flush;
}

void ProgressFiles::Write(const wire::LearnerStatus& s, const LearnerGauges& g) {
  nlohmann::json j = LearnerStatusJson(s);
  j["replay_size"] = g.replay_size;
  j["checkpoint_age_seconds"] = g.checkpoint_age_seconds;
  j["write_failures"] = g.write_failures;
  jsonl_ << j.dump() << '\n' << std::flush;
  csv_ << fmt::format(
      "{:.3f},{},{},{},{},{:.1f},{:.1f},{:.4f},{:.2f},{:.4f},{:.4f},{:.6g},{:.6g},{},",
      s.wall_seconds(), LearnerStateName(s.state()), s.episodes(), s.transitions_inserted(),
      s.q_updates(), s.inserts_per_second(), s.updates_per_second(), s.samples_per_insert(),
      s.policy_lag_mean(), s.mean_reward(), s.achievement_rate(), s.q_loss(), s.model_loss(),
      g.replay_size);
  if (s.eval_episode() > 0)
    csv_ << fmt::format("{},{:.4f},{:.4f}\n", s.eval_episode(),
                        StatusEvalMetric(s, "achievement_rate"),
                        StatusEvalMetric(s, "mean_reward"));
  else
    csv_ << ",,\n";
  csv_.flush();
  if ((!jsonl_ || !csv_) && !warned_) {
    warned_ = true;
    spdlog::warn("learner: cannot write {}/metrics.jsonl or progress.csv; training goes on", dir_);
  }
}

}  // namespace ddq
