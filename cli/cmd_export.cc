// ddq export: a snapshot's Q-network as an ONNX model, for a robot-side runtime that acts from
// the file alone (model_server/onnx/onnx_export.h describes the graph and its metadata).
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include "cli/cli.h"
#include "core/policy/policy.h"
#include "model_server/onnx/onnx_export.h"

namespace ddq::cli {
namespace {

void RegisterExport(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "export", "write a snapshot's Q-network as an ONNX model (obs [N, 30] -> q [N, |A|])");
  struct Args {
    std::string snapshot;
    std::string onnx;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--snapshot", args->snapshot, "policy snapshot (.ddq) to export")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--onnx", args->onnx, "ONNX file to write (atomically; replaces it)")->required();
  cmd->callback([args] {
    const LoadedPolicy policy = LoadPolicy(args->snapshot);
    WriteOnnx(policy, args->onnx);
    std::string layers;
    for (int s : policy.q.sizes()) layers += (layers.empty() ? "" : "-") + std::to_string(s);
    const auto bytes = std::filesystem::file_size(args->onnx);
    std::cout << "wrote " << args->onnx << ": " << bytes << " bytes, Q-network " << layers << ", "
              << policy.q.out_dim() << " actions, policy version " << policy.snapshot.version()
              << " (" << policy.snapshot.algorithm() << ")\n";
  });
}

}  // namespace

void RegisterExportCommands(CLI::App& app) { RegisterExport(app); }

}  // namespace ddq::cli
