// Shared by the long-running subcommands (stability, energy): the integrators selected by
// --integrator, and a one-line progress display on stderr when it is a terminal.
#pragma once

#include <fmt/format.h>
#include <unistd.h>

#include <cstdio>
#include <string>
#include <vector>

#include "app/common.hpp"
#include "app/jobs.hpp"

namespace odestudy::app {

// Every registered integrator when names is empty; throws UsageError for an unknown name.
inline std::vector<const IntegratorEntry*> selected_integrators(
    const std::vector<std::string>& names) {
  std::vector<const IntegratorEntry*> methods;
  if (names.empty()) {
    for (const auto& e : integrator_registry()) methods.push_back(&e);
  } else {
    for (const auto& name : names) methods.push_back(&integrator_from_flag(name));
  }
  return methods;
}

// "[k/n] what: detail", rewritten in place; silent when stderr is not a terminal, and inside a
// job run by another process or thread (the job layer shows its own progress).
class Progress {
 public:
  Progress() : enabled_(::isatty(STDERR_FILENO) != 0) {}
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;
  ~Progress() { done(); }

  void step(std::size_t total, const std::string& what) {
    head_ = fmt::format("[{}/{}] {}", ++count_, total, what);
    show(head_);
  }
  void detail(const std::string& what) { show(head_ + ": " + what); }
  // Clears the line (the count restarts for the next series of steps).
  void done() {
    if (enabled_ && shown_ && !in_job()) std::fputs("\r\033[K", stderr);
    shown_ = false;
    count_ = 0;
  }

 private:
  void show(const std::string& line) {
    if (!enabled_ || in_job()) return;
    std::fprintf(stderr, "\r\033[K%.*s", 150, line.c_str());
    std::fflush(stderr);
    shown_ = true;
  }
  bool enabled_;
  bool shown_ = false;
  std::size_t count_ = 0;
  std::string head_;
};

}  // namespace odestudy::app
