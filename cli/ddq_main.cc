// ddq: one program, one subcommand per role. `ddq --help` lists them.
#include <spdlog/cfg/env.h>
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <csignal>
#include <cstdlib>
#include <iostream>

#include "cli/cli.h"
#include "cli/signals.h"
#include "core/config/config.h"
#include "core/version/version.h"

int main(int argc, char** argv) {
  // Logs go to stderr; stdout is reserved for metrics (and --json). With DDQ_LOG_FILE (which
  // `ddq train` sets for each child: RUN/logs/learner.log, actor-N.log) every line goes to that
  // file, appended to, and only errors to stderr. SPDLOG_LEVEL sets the level (e.g. debug).
  const char* log_file = std::getenv("DDQ_LOG_FILE");
  std::shared_ptr<spdlog::logger> logger;
  std::shared_ptr<spdlog::sinks::basic_file_sink_mt> file;
  try {
    if (log_file && *log_file) {
      file = std::make_shared<spdlog::sinks::basic_file_sink_mt>(log_file, false);
      auto console = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
      console->set_level(spdlog::level::err);
      logger = std::make_shared<spdlog::logger>("ddq", spdlog::sinks_init_list{file, console});
      logger->flush_on(spdlog::level::info);
    }
  } catch (const spdlog::spdlog_ex& e) {
    std::cerr << "ddq: cannot write the log file DDQ_LOG_FILE=" << log_file << ": " << e.what()
              << "\n";
    return 1;
  }
  if (!logger) logger = spdlog::stderr_color_mt("ddq");
  spdlog::set_default_logger(logger);
  spdlog::set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
  if (file) file->set_pattern("[%Y-%m-%d %H:%M:%S.%e] [%l] %v");  // a long run spans days
  spdlog::cfg::load_env_levels();
  if (spdlog::should_log(spdlog::level::debug)) {
    std::string line;
    for (int i = 0; i < argc; ++i) line.append(i ? " " : "").append(argv[i]);
    spdlog::debug("{}: {}", ddq::VersionString(), line);
  }

  CLI::App app{"ddq: Deep Dyna-Q formation-change training service"};
  app.set_version_flag("--version", ddq::VersionString(), "print the version and git hash");
  app.require_subcommand(1);
  app.set_help_all_flag("--help-all", "help for every subcommand");
  ddq::cli::RegisterArenaCommands(app);
  ddq::cli::RegisterRenderCommands(app);
  ddq::cli::RegisterLearnCommands(app);
  ddq::cli::RegisterEvalCommands(app);
  ddq::cli::RegisterBenchCommands(app);
  ddq::cli::RegisterLearnerCommands(app);
  ddq::cli::RegisterActorCommands(app);
  ddq::cli::RegisterTrainCommands(app);
  ddq::cli::RegisterServeCommands(app);
  ddq::cli::RegisterPushPullCommands(app);
  ddq::cli::RegisterExportCommands(app);
  ddq::cli::RegisterTwinCommands(app);
  ddq::cli::RegisterTwinStudyCommands(app);
  ddq::cli::RegisterBridgeCommands(app);
  ddq::cli::RegisterFleetCommands(app);
  ddq::cli::RegisterPkiCommands(app);
  // Exit codes (README): 0 done; 1 failed; 2 a bad command line or config; 128 + the signal
  // (130 SIGINT, 143 SIGTERM) when stopped cleanly by one, after the final checkpoint.
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);  // prints the help, or the error
    return code == 0 ? 0 : 2;
  } catch (const ddq::cli::StoppedBySignal&) {
    const int sig = ddq::cli::StopSignal();
    return 128 + (sig ? sig : SIGINT);
  } catch (const ddq::ConfigError& e) {
    spdlog::error("{}", e.what());
    return 2;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
