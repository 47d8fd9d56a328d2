// MPI mode of the job layer (app/jobs.hpp). Every rank has built the same plan from the same
// command line. Rank 0 schedules on its main thread and computes on a second one; each other
// rank computes on a second thread while its main thread talks to rank 0. Only main threads
// call MPI (MPI_THREAD_FUNNELED), and they poll (MPI_Iprobe, MPI_Test, then a 2 ms sleep)
// instead of blocking, so that a waiting rank costs no processor and a busy one still answers.
//
// Messages (tag: content):
//   hello   rank -> 0   pid, host, the number of jobs and a digest of their labels: the plans agree
//   job     0 -> rank   the job's index and the results of the jobs it needs
//   result  rank -> 0   the JobResult
//   beat    rank -> 0   every 2 s: alive (a rank silent for 60 s has hung: the run ends)
//   ping    0 -> rank   after a signal: who is still there?
//   note    rank -> 0   the answer to ping, or a signal the rank received
//   stop    0 -> rank   every job has ended
//   release 0 -> rank   rank 0 has written its output: finalize
// Between stop and release a rank waits in the same sleeping poll, not in MPI_Finalize: Open
// MPI's finalize waits for every rank in a loop of progress calls and 100 us sleeps, which
// took about a tenth of a core (measured) from rank 0's writing and rendering.
// When a rank dies, mpirun sends SIGTERM to the others about a second later. Rank 0 then pings
// every rank; those that do not answer within 0.25 s are the dead ones, and its message names
// them with the jobs they were running.
#include <fmt/format.h>
#include <mpi.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <condition_variable>
#include <cstdint>
#include <cstdlib>
#include <deque>
#include <list>
#include <memory>
#include <mutex>
#include <string_view>
#include <thread>

#include "app/jobs_backend.hpp"

namespace odestudy::app {

namespace {

enum Tag : int { kHello = 1, kJob, kResult, kBeat, kPing, kNote, kStop, kRelease };

constexpr long kPollNanoseconds = 2'000'000;
constexpr double kBeatSeconds = 2.0;
constexpr double kSilenceSeconds = 60.0;
// mpirun kills the ranks left 0.5 to 1 s after its SIGTERM (Open MPI 4.1, measured): the roll
// call and the message must be done before.
constexpr double kRollCallSeconds = 0.25;
// A rank that noted a signal and heard nothing back from rank 0 for this long leaves.
constexpr double kOrphanSeconds = 3.0;

struct Hello {
  long pid = 0;
  std::string host;
  std::uint64_t jobs = 0;
  std::uint64_t digest = 0;
};

struct JobMessage {
  std::uint64_t index = 0;
  std::vector<Bytes> needs;
};

}  // namespace

template <>
struct wire::Fields<Hello> {
  template <class Io>
  static void apply(Io& io, Hello& h) {
    io(h.pid, h.host, h.jobs, h.digest);
  }
};

template <>
struct wire::Fields<JobMessage> {
  template <class Io>
  static void apply(Io& io, JobMessage& m) {
    io(m.index, m.needs);
  }
};

namespace {

void pause() {
  const timespec t{0, kPollNanoseconds};
  ::nanosleep(&t, nullptr);
}

std::string host_name() {
  char name[256] = {0};
  ::gethostname(name, sizeof name - 1);
  return name;
}

// FNV-1a over the labels: two ranks with different plans (another binary, another command
// line) are refused before any job runs.
std::uint64_t digest(const Plan& plan) {
  std::uint64_t h = 14695981039346656037ull;
  for (const PlanJob& j : plan.jobs)
    for (char c : j.label + '\n') {
      h ^= static_cast<unsigned char>(c);
      h *= 1099511628211ull;
    }
  return h;
}

Hello hello_of(const Plan& plan) {
  return {static_cast<long>(::getpid()), host_name(), plan.jobs.size(), digest(plan)};
}

// Non-blocking sends whose buffers live until MPI is done with them.
class Outbox {
 public:
  void send(int to, Tag tag, Bytes bytes) {
    if (bytes.size() > static_cast<std::size_t>(INT32_MAX))
      throw std::runtime_error("a job result over 2 GiB cannot be sent");
    pending_.push_back({std::move(bytes), MPI_REQUEST_NULL});
    auto& p = pending_.back();
    MPI_Isend(p.bytes.data(), static_cast<int>(p.bytes.size()), MPI_BYTE, to, tag, MPI_COMM_WORLD,
              &p.request);
  }
  void progress() {
    for (auto it = pending_.begin(); it != pending_.end();) {
      int done = 0;
      MPI_Test(&it->request, &done, MPI_STATUS_IGNORE);
      it = done ? pending_.erase(it) : std::next(it);
    }
  }
  // Waits until every send is done (or `seconds` have passed).
  void flush(double seconds) {
    const auto start = Clock::now();
    for (progress(); !pending_.empty() && seconds_since(start) < seconds; progress()) pause();
  }

 private:
  struct Pending {
    Bytes bytes;
    MPI_Request request;
  };
  std::list<Pending> pending_;  // a list: MPI holds pointers into the buffers
};

struct Message {
  int source = 0;
  int tag = 0;
  Bytes bytes;
};

// Receives that never block. A message is matched (MPI_Improbe) and received into its own
// buffer (MPI_Imrecv); it is handed out once complete, in the order of its source. A blocking
// receive hung for good when its sender died with the message on the way: Open MPI reads a
// large message out of the sender's memory (process_vm_readv), the read fails once the sender
// is gone, and the receive waits for a resend that never comes. The main thread then could not
// take mpirun's SIGTERM, and mpirun's SIGKILL ended the run without a word. Now that receive
// stays pending, the loop goes on, and the sender is one that does not answer the roll call.
class Inbox {
 public:
  explicit Inbox(int ranks) : from_(static_cast<std::size_t>(ranks)) {}
  // A receive still posted (a message matched after the last one the loop wanted, or one from
  // a rank that died) keeps its buffer: MPI may still write into it. No waiting here: after a
  // rank died, rank 0 has a fraction of a second left to say so.
  ~Inbox() {
    for (auto& queue : from_) {
      while (!queue.empty()) {
        int done = 0;
        MPI_Test(&queue.front().request, &done, MPI_STATUS_IGNORE);
        if (!done) break;
        queue.pop_front();
      }
      if (!queue.empty()) new std::deque<Pending>(std::move(queue));  // the buffers stay put
    }
  }
  Inbox(const Inbox&) = delete;
  Inbox& operator=(const Inbox&) = delete;

  // The next complete message from `source` (MPI_ANY_SOURCE: from any rank), if any.
  std::optional<Message> poll(int source) {
    while (true) {
      int flag = 0;
      MPI_Message handle;
      MPI_Status status;
      MPI_Improbe(source, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &handle, &status);
      if (!flag) break;
      int count = 0;
      MPI_Get_count(&status, MPI_BYTE, &count);
      // A deque keeps its elements in place when one is added or removed at an end.
      auto& queue = from_[static_cast<std::size_t>(status.MPI_SOURCE)];
      queue.push_back(
          {{status.MPI_SOURCE, status.MPI_TAG, Bytes(static_cast<std::size_t>(count), '\0')},
           MPI_REQUEST_NULL});
      Pending& p = queue.back();
      MPI_Imrecv(p.message.bytes.data(), count, MPI_BYTE, &handle, &p.request);
    }
    const std::size_t first = source == MPI_ANY_SOURCE ? 0 : static_cast<std::size_t>(source);
    const std::size_t last = source == MPI_ANY_SOURCE ? from_.size() : first + 1;
    for (std::size_t r = first; r < last; ++r) {
      auto& queue = from_[r];
      if (queue.empty()) continue;
      int done = 0;
      MPI_Test(&queue.front().request, &done, MPI_STATUS_IGNORE);
      if (!done) continue;
      Message m = std::move(queue.front().message);
      queue.pop_front();
      return m;
    }
    return std::nullopt;
  }

 private:
  struct Pending {
    Message message;
    MPI_Request request;
  };
  std::vector<std::deque<Pending>> from_;  // by source rank
};

// The thread that computes this rank's jobs, one at a time, with SIGINT and SIGTERM blocked
// (the main thread takes them). Its state is shared with the thread, so that a thread still
// running a job when the run is aborted can be left to the end of the process.
class ComputeThread {
 public:
  explicit ComputeThread(const Plan& plan) : state_(std::make_shared<State>(plan)) {
    sigset_t block, old;
    sigemptyset(&block);
    sigaddset(&block, SIGINT);
    sigaddset(&block, SIGTERM);
    ::pthread_sigmask(SIG_BLOCK, &block, &old);
    thread_ = std::thread([state = state_] {
      // Named, so that a debugger or a test sees which thread runs the jobs (its processor time
      // is the jobs' alone: start-up and polling run on the main thread).
      ::pthread_setname_np(::pthread_self(), "odestudy-jobs");
      state->loop();
    });
    ::pthread_sigmask(SIG_SETMASK, &old, nullptr);
  }
  ~ComputeThread() {
    bool busy = false;
    {
      const std::lock_guard<std::mutex> lock(state_->mutex);
      state_->quit = true;
      busy = state_->job.has_value();
    }
    state_->wake.notify_all();
    if (busy) {
      thread_.detach();
    } else {
      thread_.join();
    }
  }
  ComputeThread(const ComputeThread&) = delete;
  ComputeThread& operator=(const ComputeThread&) = delete;

  void submit(std::size_t i, std::vector<Bytes> needs) {
    {
      const std::lock_guard<std::mutex> lock(state_->mutex);
      state_->job = i;
      state_->needs = std::move(needs);
    }
    state_->wake.notify_all();
  }
  std::optional<JobResult> take() {
    const std::lock_guard<std::mutex> lock(state_->mutex);
    std::optional<JobResult> r = std::move(state_->result);
    state_->result.reset();
    return r;
  }

 private:
  struct State {
    explicit State(const Plan& p) : plan(p) {}
    void loop() {
      std::unique_lock<std::mutex> lock(mutex);
      while (true) {
        wake.wait(lock, [this] { return quit || (job && !result); });
        if (quit) return;
        const std::size_t i = *job;
        std::vector<const Bytes*> pointers;
        for (const Bytes& b : needs) pointers.push_back(&b);
        lock.unlock();
        JobResult r = compute(plan, i, pointers);
        lock.lock();
        job.reset();
        result = std::move(r);
      }
    }
    const Plan& plan;
    std::mutex mutex;
    std::condition_variable wake;
    std::optional<std::size_t> job;
    std::vector<Bytes> needs;
    std::optional<JobResult> result;
    bool quit = false;
  };
  std::shared_ptr<State> state_;
  std::thread thread_;
};

struct RankState {
  bool ready = false;  // its hello has come (rank 0: at once)
  std::optional<std::size_t> job;
  Clock::time_point started, heard;
  long pid = 0;
  std::string host;
};

// For the tests (tests/jobs/test_mpi.cpp): ODESTUDY_FAULT=die-after-result kills a rank other
// than 0 (SIGKILL, as kill(1) would) right after it posted its first result, before rank 0 can
// have received it: a rank that dies while its result is on the way. Nothing else reads it.
bool fault_requested(std::string_view fault) {
  const char* v = std::getenv("ODESTUDY_FAULT");
  return v != nullptr && fault == v;
}

std::string who(int rank, const RankState& r) {
  return r.pid != 0 ? fmt::format("rank {} (pid {} on {})", rank, r.pid, r.host)
                    : fmt::format("rank {}", rank);
}

}  // namespace

MpiRanks::MpiRanks() {
  int provided = 0;
  MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
  if (provided < MPI_THREAD_FUNNELED)
    throw std::runtime_error("MPI provides no MPI_THREAD_FUNNELED support");
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
  // A send to a rank that died returns an error instead of ending this one.
  MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
}

MpiRanks::~MpiRanks() {
  if (rank_ == 0) {
    Outbox outbox;
    for (int k = 1; k < size_; ++k) outbox.send(k, kRelease, {});
    outbox.flush(10.0);
  }
  MPI_Finalize();
}

void MpiRanks::abort(int code) {
  std::fflush(stderr);
  MPI_Abort(MPI_COMM_WORLD, code);
  std::_Exit(code);
}

std::optional<Stop> MpiRanks::lead(Scheduler& s, double timeout) {
  const Plan& plan = s.plan();
  const Hello mine = hello_of(plan);
  std::vector<RankState> ranks(static_cast<std::size_t>(size_));
  const auto begin = Clock::now();
  for (RankState& r : ranks) r.heard = begin;
  ranks[0].ready = true;
  ranks[0].pid = mine.pid;
  ranks[0].host = mine.host;
  ComputeThread local(plan);
  Outbox outbox;
  Inbox inbox(size_);
  auto running = [&] {
    std::size_t n = 0;
    for (const RankState& r : ranks) n += r.job ? 1 : 0;
    return n;
  };
  auto finished = [&](int rank, JobResult result) {
    RankState& r = ranks[static_cast<std::size_t>(rank)];
    result.worker = rank;
    const std::size_t i = *r.job;
    r.job.reset();
    s.done(i, std::move(result));
    show_progress(s, running(), plan.jobs[i].label);
  };
  // After a signal (here, or noted by rank `noted`): the ranks that do not answer a ping have
  // ended.
  auto roll_call = [&](int signo, int noted) {
    for (int r = 1; r < size_; ++r) outbox.send(r, kPing, {});
    std::vector<bool> answered(ranks.size(), false);
    answered[0] = true;
    answered[static_cast<std::size_t>(noted)] = true;
    bool all_signalled = true;  // every rank that answered had received a signal itself
    const auto start = Clock::now();
    while (seconds_since(start) < kRollCallSeconds &&
           std::find(answered.begin(), answered.end(), false) != answered.end()) {
      while (auto m = inbox.poll(MPI_ANY_SOURCE))
        if (m->tag == kNote) {
          answered[static_cast<std::size_t>(m->source)] = true;
          all_signalled = all_signalled && wire::decode<int>(m->bytes) != 0;
        }
      outbox.progress();
      pause();
    }
    std::vector<std::string> gone;
    for (std::size_t r = 1; r < ranks.size(); ++r)
      if (!answered[r])
        gone.push_back(fmt::format("{} ended {}", who(static_cast<int>(r), ranks[r]),
                                   ranks[r].job ? "while running " + s.describe(*ranks[r].job)
                                                : std::string("between jobs")));
    if (gone.empty()) return Stop{signo, "", all_signalled};
    return Stop{signo, fmt::format("{} (mpirun then stops the other ranks)", fmt::join(gone, "; ")),
                all_signalled};
  };

  auto tick = Clock::now();
  while (!s.finished()) {
    // A pause of this rank itself (stopped, swapped out) is no one else's silence.
    if (const double gap = seconds_since(tick); gap > 5.0)
      for (RankState& r : ranks)
        r.heard += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(gap));
    tick = Clock::now();
    if (const int signo = pending_signal()) return roll_call(signo, 0);
    while (auto m = inbox.poll(MPI_ANY_SOURCE)) {
      RankState& r = ranks[static_cast<std::size_t>(m->source)];
      r.heard = Clock::now();
      if (m->tag == kHello) {
        const auto h = wire::decode<Hello>(m->bytes);
        r.pid = h.pid;
        r.host = h.host;
        if (h.jobs != mine.jobs || h.digest != mine.digest)
          return Stop{0, fmt::format("{} built another job list ({} jobs, {} here): run the same "
                                     "odestudy and command line on every rank",
                                     who(m->source, r), h.jobs, mine.jobs)};
        r.ready = true;
      } else if (m->tag == kResult && r.job) {
        finished(m->source, wire::decode<JobResult>(m->bytes));
      } else if (m->tag == kNote) {
        // A rank received a signal that this one did not (kill(1) of one rank): stop the run.
        return roll_call(std::max(1, wire::decode<int>(m->bytes)), m->source);
      }
    }
    if (auto r = local.take()) finished(0, std::move(*r));
    for (int k = 0; k < size_; ++k) {
      RankState& r = ranks[static_cast<std::size_t>(k)];
      if (!r.ready || r.job) continue;
      const auto i = s.next();
      if (!i) break;
      r.job = *i;
      r.started = Clock::now();
      std::vector<Bytes> needs;
      for (const Bytes* b : s.needs(*i)) needs.push_back(*b);
      if (k == 0) {
        local.submit(*i, std::move(needs));
      } else {
        outbox.send(k, kJob, wire::encode(JobMessage{*i, std::move(needs)}));
      }
      show_progress(s, running(), plan.jobs[*i].label);
    }
    for (int k = 0; k < size_; ++k) {
      const RankState& r = ranks[static_cast<std::size_t>(k)];
      if (r.job && timeout > 0.0 && seconds_since(r.started) > timeout)
        return Stop{0, fmt::format("{} has run {} for longer than --job-timeout {:g} s", who(k, r),
                                   s.describe(*r.job), timeout)};
      if (k > 0 && seconds_since(r.heard) > kSilenceSeconds)
        return Stop{0, fmt::format("{} has not answered for {:g} s{}", who(k, r), kSilenceSeconds,
                                   r.job ? " while running " + s.describe(*r.job) : "")};
    }
    outbox.progress();
    pause();
  }
  for (int k = 1; k < size_; ++k) outbox.send(k, kStop, {});
  outbox.flush(10.0);
  return std::nullopt;
}

void MpiRanks::serve(const Plan& plan) {
  const InterruptGuard guard;
  const bool die_after_result = fault_requested("die-after-result");
  ComputeThread compute(plan);
  Outbox outbox;
  Inbox inbox(size_);
  outbox.send(0, kHello, wire::encode(hello_of(plan)));
  auto beat = Clock::now();
  std::optional<Clock::time_point> noted;
  while (true) {
    if (const int signo = pending_signal(); signo != 0 && !noted) {
      outbox.send(0, kNote, wire::encode(signo));
      noted = Clock::now();
    }
    if (noted && seconds_since(*noted) > kOrphanSeconds) std::_Exit(128 + pending_signal());
    while (auto m = inbox.poll(0)) {
      if (noted) noted = Clock::now();  // rank 0 is there: it ends the run
      if (m->tag == kJob) {
        auto job = wire::decode<JobMessage>(m->bytes);
        compute.submit(static_cast<std::size_t>(job.index), std::move(job.needs));
      } else if (m->tag == kPing) {
        outbox.send(0, kNote, wire::encode(pending_signal()));
      } else if (m->tag == kRelease) {  // rank 0 ended before handing out the jobs
        outbox.flush(10.0);
        return;
      } else if (m->tag == kStop) {
        outbox.flush(10.0);
        // Rank 0 writes; a signal now is caught and waits, as on rank 0 (mpirun ends this rank
        // if rank 0 dies).
        while (true) {
          while (auto r = inbox.poll(0))
            if (r->tag == kRelease) return;
          pause();
        }
      }
    }
    if (auto r = compute.take()) {
      outbox.send(0, kResult, wire::encode(*r));
      if (die_after_result) ::raise(SIGKILL);
    }
    if (seconds_since(beat) > kBeatSeconds) {
      outbox.send(0, kBeat, {});
      beat = Clock::now();
    }
    outbox.progress();
    pause();
  }
}

}  // namespace odestudy::app
