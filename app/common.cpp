#include "app/common.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>

namespace odestudy::app {

double parse_flag(const std::string& flag, const std::string& text, const ParameterSpec& spec) {
  Parameters p({spec});
  try {
    p.set(spec.name, text);
  } catch (const InvalidParameter&) {
    throw UsageError(
        fmt::format("{}: invalid value '{}'; accepted: {}", flag, text, spec.accepted()));
  }
  return p.real(spec.name);
}

std::unique_ptr<Problem> problem_from_flags(const std::string& name,
                                            const std::vector<std::string>& sets) {
  if (find_problem(name) == nullptr) {
    throw UsageError(fmt::format("--problem: unknown problem '{}'; accepted: {}", name,
                                 fmt::join(problem_names(), ", ")));
  }
  try {
    return make_problem(name, sets);
  } catch (const InvalidParameter& e) {
    throw UsageError(fmt::format("--set ({}): {}", name, e.what()));
  }
}

const IntegratorEntry& integrator_from_flag(const std::string& name) {
  const IntegratorEntry* e = find_integrator(name);
  if (e == nullptr) {
    throw UsageError(fmt::format("--integrator: unknown integrator '{}'; accepted: {}", name,
                                 fmt::join(integrator_names(), ", ")));
  }
  return *e;
}

Parameters integrator_options(const IntegratorEntry& entry, const std::vector<std::string>& opts,
                              const std::string& rtol, const std::string& atol) {
  Parameters p(entry.options);
  auto apply = [&](const std::string& flag, const std::string& key, const std::string& value) {
    try {
      p.set(key, value);
    } catch (const InvalidParameter& e) {
      throw UsageError(fmt::format("{} ({}): {}", flag, entry.info.name, e.what()));
    }
  };
  for (const auto& o : opts) {
    std::pair<std::string, std::string> kv;
    try {
      kv = split_assignment(o);
    } catch (const InvalidParameter& e) {
      throw UsageError(fmt::format("--opt: {}", e.what()));
    }
    apply("--opt", kv.first, kv.second);
  }
  if (!rtol.empty()) apply("--rtol", "rtol", rtol);
  if (!atol.empty()) apply("--atol", "atol", atol);
  return p;
}

AtomicFile::AtomicFile(std::string flag, std::string path)
    : flag_(std::move(flag)),
      path_(std::move(path)),
      tmp_(fmt::format("{}.tmp.{}", path_, static_cast<long>(::getpid()))) {
  out_.open(tmp_, std::ios::out | std::ios::trunc);
  if (!out_) {
    throw UsageError(fmt::format("{}: cannot write '{}': {}", flag_, path_, std::strerror(errno)));
  }
  out_.precision(17);
}

AtomicFile::~AtomicFile() {
  if (!committed_) {
    out_.close();
    std::remove(tmp_.c_str());
  }
}

void AtomicFile::commit() {
  out_.flush();
  const bool ok = static_cast<bool>(out_);
  out_.close();
  if (!ok || std::rename(tmp_.c_str(), path_.c_str()) != 0) {
    std::remove(tmp_.c_str());
    throw std::runtime_error(fmt::format("{}: writing '{}' failed", flag_, path_));
  }
  committed_ = true;
}

std::string surface_triangles_path(const std::string& surface_path) {
  return std::filesystem::path(surface_path).replace_extension(".triangles.csv").string();
}

nlohmann::json json_number(const std::optional<double>& v) {
  return v && std::isfinite(*v) ? nlohmann::json(*v) : nlohmann::json();
}

nlohmann::json work_counters_json(const std::vector<WorkCounter>& counters) {
  nlohmann::json j = nlohmann::json::object();
  for (const WorkCounter& c : counters) j[c.name] = json_number(c.value);
  return j;
}

nlohmann::json parameters_json(const Parameters& p) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& s : p.specs()) {
    switch (s.kind) {
      case ParameterKind::boolean:
        j[s.name] = p.flag(s.name);
        break;
      case ParameterKind::choice:
        j[s.name] = p.choice(s.name);
        break;
      case ParameterKind::integer:
        j[s.name] = p.integer(s.name);
        break;
      case ParameterKind::real:
        j[s.name] = p.real(s.name);
        break;
      case ParameterKind::text:
        j[s.name] = p.string(s.name);
        break;
    }
  }
  return j;
}

}  // namespace odestudy::app
