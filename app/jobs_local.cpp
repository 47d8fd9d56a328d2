// Local mode of the job layer (app/jobs.hpp): every job runs in a process forked from this one
// (which holds the plan already: nothing is parsed or sent), at most N at a time, and writes
// its result into a pipe; this process only schedules. Forked, not spawned: the child starts
// with the parent's memory, and the parent has run no job (no OpenMP team, no SUNDIALS state)
// when it forks. A job that crashes its process is a failed job; an interrupt, or a job past
// --job-timeout, stops every running one.
#include <fmt/format.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <iostream>

#include "app/jobs_backend.hpp"

namespace odestudy::app {

namespace {

struct Running {
  pid_t pid = 0;
  int fd = -1;  // the read end of the job's pipe
  std::size_t job = 0;
  int slot = 0;
  Bytes data;
  Clock::time_point started;
};

void write_all(int fd, const Bytes& bytes) {
  std::size_t at = 0;
  while (at < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + at, bytes.size() - at);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;  // the parent is gone
    at += static_cast<std::size_t>(n);
  }
}

Running launch(Scheduler& s, std::size_t i, int slot, const std::vector<Running>& running) {
  int fds[2];
  if (::pipe(fds) != 0) throw std::runtime_error(fmt::format("pipe: {}", std::strerror(errno)));
  std::cout.flush();  // or the child would print the parent's buffered output again
  std::fflush(stdout);
  std::fflush(stderr);
  const std::vector<const Bytes*> needs = s.needs(i);
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error(fmt::format("fork: {}", std::strerror(errno)));
  if (pid == 0) {
    ::close(fds[0]);
    for (const Running& r : running) ::close(r.fd);
    ::signal(SIGINT, SIG_DFL);
    ::signal(SIGTERM, SIG_DFL);
    JobResult r = compute(s.plan(), i, needs);
    r.worker = slot;
    write_all(fds[1], wire::encode(r));
    std::cout.flush();
    std::fflush(stdout);
    ::_exit(0);  // no destructors: the parent's open output files are the parent's
  }
  ::close(fds[1]);
  return {pid, fds[0], i, slot, {}, Clock::now()};
}

// The result from what the process wrote and how it ended.
JobResult ended(const Running& r, int status) {
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
    try {
      return wire::decode<JobResult>(r.data);
    } catch (const std::exception& e) {
      JobResult bad;
      bad.error =
          fmt::format("its process {} ended with an unreadable result: {}", r.pid, e.what());
      return bad;
    }
  }
  JobResult bad;
  bad.worker = r.slot;
  bad.seconds = seconds_since(r.started);
  bad.error = WIFSIGNALED(status)
                  ? fmt::format("its process {} was killed by signal {} ({})", r.pid,
                                WTERMSIG(status), ::strsignal(WTERMSIG(status)))
                  : fmt::format("its process {} exited with code {} and no result", r.pid,
                                WEXITSTATUS(status));
  return bad;
}

// SIGTERM to every running job, SIGKILL to those still there after two seconds.
void stop_all(std::vector<Running>& running) {
  for (const Running& r : running) ::kill(r.pid, SIGTERM);
  for (int tick = 0; !running.empty(); ++tick) {
    for (auto it = running.begin(); it != running.end();) {
      int status = 0;
      if (::waitpid(it->pid, &status, WNOHANG) != 0) {
        ::close(it->fd);
        it = running.erase(it);
      } else {
        if (tick == 40) ::kill(it->pid, SIGKILL);  // 40 x 50 ms
        ++it;
      }
    }
    const timespec pause{0, 50'000'000};
    if (!running.empty()) ::nanosleep(&pause, nullptr);
  }
}

}  // namespace

std::optional<Stop> run_local(Scheduler& s, int processes, double timeout) {
  std::vector<Running> running;
  std::vector<bool> slot_used(static_cast<std::size_t>(processes), false);
  std::optional<Stop> stop;
  while (!s.finished() && !stop) {
    if (const int signo = pending_signal()) {
      stop = Stop{signo, ""};
      break;
    }
    while (static_cast<int>(running.size()) < processes) {
      const auto i = s.next();
      if (!i) break;
      int slot = 0;
      while (slot_used[static_cast<std::size_t>(slot)]) ++slot;
      slot_used[static_cast<std::size_t>(slot)] = true;
      running.push_back(launch(s, *i, slot, running));
      show_progress(s, running.size(), s.plan().jobs[*i].label);
    }
    if (running.empty()) break;  // every job has ended (needs only point back)
    std::vector<pollfd> fds;
    for (const Running& r : running) fds.push_back({r.fd, POLLIN, 0});
    if (::poll(fds.data(), fds.size(), 100) < 0 && errno != EINTR)
      throw std::runtime_error(fmt::format("poll: {}", std::strerror(errno)));
    for (std::size_t k = fds.size(); k-- > 0;) {
      if ((fds[k].revents & (POLLIN | POLLHUP | POLLERR)) == 0) continue;
      Running& r = running[k];
      char buffer[1 << 16];
      const ssize_t n = ::read(r.fd, buffer, sizeof buffer);
      if (n > 0) {
        r.data.append(buffer, static_cast<std::size_t>(n));
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      int status = 0;  // end of the pipe: the process has exited, or is about to
      while (::waitpid(r.pid, &status, 0) < 0 && errno == EINTR) {
      }
      ::close(r.fd);
      slot_used[static_cast<std::size_t>(r.slot)] = false;
      const std::size_t job = r.job;
      JobResult result = ended(r, status);
      running.erase(running.begin() + static_cast<std::ptrdiff_t>(k));
      s.done(job, std::move(result));
      show_progress(s, running.size(), s.plan().jobs[job].label);
    }
    for (const Running& r : running)
      if (timeout > 0.0 && seconds_since(r.started) > timeout) {
        stop = Stop{0, fmt::format("{} ran longer than --job-timeout {:g} s (local process {})",
                                   s.describe(r.job), timeout, r.pid)};
        break;
      }
  }
  if (stop) stop_all(running);
  return stop;
}

}  // namespace odestudy::app
