#include "bench/bench_util.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <thread>

#include "core/config/config.h"
#include "core/security/pki.h"

namespace ddq::bench {

void UseSecurity(DdqConfig* cfg, const std::string& security, const std::string& dir) {
  if (security == "none") return;
  if (security != "sign" && security != "encrypt")
    throw ConfigError("--security '" + security + "': none, sign or encrypt");
  pki::PkiOptions o;
  o.training_domain = o.robots_domain = cfg->dds.domain;
  pki::InitPki(dir, o);
  cfg->dds.security_dir = dir;
  cfg->dds.protection = security == "sign" ? DdsProtection::kSign : DdsProtection::kEncrypt;
}

DdsDef AsRole(DdsDef d, const char* role) {
  if (!d.security_dir.empty()) d.security_role = role;
  return d;
}

std::string SecurityName(const DdsDef& d) {
  return d.security_dir.empty() ? "none" : Name(d.protection);
}

namespace fs = std::filesystem;

void UseLocalDomain(DdqConfig* cfg, int domain) {
  if (domain < 60 || domain > 69)
    throw ConfigError("--domain " + std::to_string(domain) + " must be in [60, 69]");
  cfg->dds.profile = DdsProfile::kLocal;
  cfg->dds.domain = domain;
}

ScratchDir::ScratchDir(const std::string& tag) {
  path =
      (fs::temp_directory_path() / ("ddq-bench-" + tag + "-" + std::to_string(getpid()))).string();
  fs::remove_all(path);
  fs::create_directories(path);
}

ScratchDir::~ScratchDir() {
  std::error_code ec;
  fs::remove_all(path, ec);
}

bool SleepUnless(double seconds, const std::atomic<bool>* stop) {
  const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                      std::chrono::duration<double>(seconds));
  while (Clock::now() < end) {
    if (stop && stop->load()) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

double ProcessCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double pos = q * double(v.size() - 1);
  const size_t lo = size_t(pos), hi = std::min(v.size() - 1, lo + 1);
  return v[lo] + (v[hi] - v[lo]) * (pos - double(lo));
}

}  // namespace ddq::bench
