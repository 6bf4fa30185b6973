#include "core/metrics/metrics.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <httplib.h>
#include <spdlog/spdlog.h>
#include <sys/file.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <thread>

#include "core/config/host_address.h"
#include "core/io/files.h"
#include "core/metrics/http_bind.h"

namespace ddq::metrics {
namespace {

std::string FormatValue(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  return fmt::format("{}", v);
}

// Help text on one line, with backslash and newline escaped as the format asks.
std::string EscapeHelp(std::string_view s) {
  std::string out;
  for (const char c : s) {
    if (c == '\\')
      out += "\\\\";
    else if (c == '\n')
      out += "\\n";
    else
      out += c;
  }
  return out;
}

// flock on "<file>.lock" for the lifetime of the object.
class FileLock {
 public:
  explicit FileLock(const std::string& file) {
    const std::string path = file + ".lock";
    fd_ = open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw SnapshotError(path, "cannot open: " + ErrnoText(errno));
    while (flock(fd_, LOCK_EX) != 0 && errno == EINTR) {
    }
  }
  ~FileLock() { close(fd_); }
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

 private:
  int fd_ = -1;
};

nlohmann::json ReadTargets(const std::string& file) {
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) return nlohmann::json::array();
  try {
    nlohmann::json j = nlohmann::json::parse(ReadFileBounded(file, 16 << 20));
    if (j.is_array()) return j;
  } catch (const std::exception&) {
  }
  spdlog::warn("{} is not a JSON list of Prometheus targets; replacing it", file);
  return nlohmann::json::array();
}

void RemoveNamed(nlohmann::json* list, const std::string& name) {
  nlohmann::json kept = nlohmann::json::array();
  for (auto& g : *list) {
    const bool same = g.is_object() && g.contains("labels") && g["labels"].is_object() &&
                      g["labels"].value("name", "") == name;
    if (!same) kept.push_back(std::move(g));
  }
  *list = std::move(kept);
}

}  // namespace

std::string FormatLabels(const Labels& labels) {
  if (labels.empty()) return "";
  std::string out = "{";
  for (size_t i = 0; i < labels.size(); ++i) {
    if (i) out += ',';
    out += labels[i].first;
    out += "=\"";
    for (const char c : labels[i].second) {
      if (c == '\\' || c == '"')
        out += '\\', out += c;
      else if (c == '\n')
        out += "\\n";
      else
        out += c;
    }
    out += '"';
  }
  return out + "}";
}

void MetricsText::Add(std::string_view type, std::string_view name, std::string_view help,
                      double value, const Labels& labels) {
  if (name != family_) {
    family_ = std::string(name);
    text_.append("# HELP ").append(name).append(" ").append(EscapeHelp(help)).append("\n");
    text_.append("# TYPE ").append(name).append(" ").append(type).append("\n");
  }
  text_.append(name).append(FormatLabels(labels)).append(" ").append(FormatValue(value));
  text_ += '\n';
}

void MetricsText::Counter(std::string_view name, std::string_view help, double value,
                          const Labels& labels) {
  Add("counter", name, help, value, labels);
}

void MetricsText::Gauge(std::string_view name, std::string_view help, double value,
                        const Labels& labels) {
  Add("gauge", name, help, value, labels);
}

struct MetricsServer::Impl {
  httplib::Server http;
  std::mutex mu;
  std::string page;
  std::thread thread;
};

MetricsServer::MetricsServer(const std::string& host, int port, const HostResolver& resolve)
    : impl_(std::make_unique<Impl>()) {
  const BindAddress bind = ChooseBindAddress(host, "metrics", resolve);
  if (!bind.note.empty()) spdlog::info("metrics: {}", bind.note);
  address_ = bind.address;
  Impl& m = *impl_;
  m.http.Get("/metrics", [this](const httplib::Request&, httplib::Response& res) {
    std::string page;
    {
      std::lock_guard<std::mutex> lock(impl_->mu);
      page = impl_->page;
    }
    res.set_content(std::move(page), "text/plain; version=0.0.4; charset=utf-8");
  });
  m.http.Get("/healthz", [](const httplib::Request&, httplib::Response& res) {
    res.set_content("ok\n", "text/plain");
  });
  m.http.set_keep_alive_max_count(100);
  BindExclusively(m.http);
  port_ = port == 0 ? m.http.bind_to_any_port(address_)
                    : (m.http.bind_to_port(address_, port) ? port : -1);
  if (port_ <= 0)
    throw std::runtime_error(
        fmt::format("cannot serve metrics on {} (in use, or not an address of this host)",
                    HostPort(address_, port)));
  m.thread = std::thread([&m] { m.http.listen_after_bind(); });
}

MetricsServer::~MetricsServer() {
  impl_->http.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
}

void MetricsServer::Set(std::string text) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->page = std::move(text);
}

std::string MetricsServer::target() const {
  if (address_ == "0.0.0.0" || address_ == "::") {  // every interface: name the machine
    char name[256] = {};
    return fmt::format("{}:{}", gethostname(name, sizeof(name) - 1) == 0 ? name : "127.0.0.1",
                       port_);
  }
  return HostPort(address_, port_);
}

std::string MetricsServer::url() const { return "http://" + target() + "/metrics"; }

void RegisterEndpoint(const std::string& file, const std::string& name, const std::string& role,
                      const std::string& target, const std::string& path) {
  const std::filesystem::path dir = std::filesystem::path(file).parent_path();
  if (!dir.empty()) std::filesystem::create_directories(dir);
  FileLock lock(file);
  nlohmann::json list = ReadTargets(file);
  RemoveNamed(&list, name);
  nlohmann::json labels = {{"job", "ddq"},
                           {"role", role},
                           {"name", name},
                           {"pid", std::to_string(getpid())},
                           {"url", "http://" + target + path}};
  if (path != "/metrics") labels["__metrics_path__"] = path;
  list.push_back({{"targets", {target}}, {"labels", labels}});
  WriteFileAtomic(file, {list.dump(2) + "\n"});
}

void UnregisterEndpoint(const std::string& file, const std::string& name) {
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) return;
  FileLock lock(file);
  nlohmann::json list = ReadTargets(file);
  RemoveNamed(&list, name);
  WriteFileAtomic(file, {list.dump(2) + "\n"});
}

ListedServer::ListedServer(const std::string& host, int port, const std::string& endpoints_file,
                           const std::string& name, const std::string& role)
    : server_(host, port), file_(endpoints_file), name_(name) {
  if (!file_.empty()) RegisterEndpoint(file_, name_, role, server_.target());
}

ListedServer::~ListedServer() {
  if (file_.empty()) return;
  try {
    UnregisterEndpoint(file_, name_);
  } catch (const std::exception& e) {
    spdlog::warn("cannot remove {} from {}: {}", name_, file_, e.what());
  }
}

}  // namespace ddq::metrics
