// ddq: one program, one subcommand per role. `ddq --help` lists them.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <csignal>
#include <iostream>

#include "core/config/config.h"
#include "deploy/cli.h"
#include "deploy/signals.h"

int main(int argc, char** argv) {
  // Logs go to stderr; stdout is reserved for metrics (and --json).
  spdlog::set_default_logger(spdlog::stderr_color_mt("ddq"));
  spdlog::set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");

  CLI::App app{"ddq: Deep Dyna-Q formation-change training service"};
  app.require_subcommand(1);
  app.set_help_all_flag("--help-all", "help for every subcommand");
  ddq::cli::RegisterArenaCommands(app);
  ddq::cli::RegisterLearnCommands(app);
  ddq::cli::RegisterBenchCommands(app);
  ddq::cli::RegisterServiceCommands(app);
  ddq::cli::RegisterModelServerCommands(app);
  ddq::cli::RegisterExportCommands(app);
  ddq::cli::RegisterTwinCommands(app);
  ddq::cli::RegisterBridgeCommands(app);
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
