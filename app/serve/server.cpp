#include "app/serve/server.hpp"

#include <fmt/format.h>
// After Eigen (through server.hpp): httplib.h brings <resolv.h>, whose macro _res breaks
// Eigen's headers.
#include <httplib.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <map>
#include <random>

#include "app/common.hpp"

namespace odestudy::serve {

using app::UsageError;

namespace {

// A request that fails with an HTTP status other than 400.
struct HttpError {
  int status;
  std::string message;
};

// Worker threads: each open stream holds one; the rest serve requests (a browser keeps up to six
// connections to a host alive).
constexpr int kSpareThreads = 8;
// How long a stream waits for an event before it sends a comment line (which also finds out
// that the page has gone).
constexpr std::chrono::milliseconds kStreamPoll{500};

void reply(httplib::Response& res, int status, const nlohmann::json& body) {
  res.status = status;
  res.set_content(body.dump(), "application/json");
}

void reply_error(httplib::Response& res, int status, const std::string& message) {
  reply(res, status, {{"error", message}});
}

nlohmann::json request_json(const httplib::Request& req) {
  if (req.body.empty()) return nlohmann::json::object();
  try {
    return nlohmann::json::parse(req.body);
  } catch (const nlohmann::json::parse_error& e) {
    // what() is "[json.exception.parse_error.101] parse error at ...": keep the second part.
    std::string what = e.what();
    const auto end = what.find("] ");
    if (end != std::string::npos) what = what.substr(end + 2);
    throw UsageError(fmt::format("malformed JSON in the request body: {}", what));
  }
}

std::string session_id(const nlohmann::json& body) {
  if (!body.is_object() || !body.contains("session"))
    throw UsageError("session: missing; accepted: the id that POST /api/session returned");
  return control_text(body["session"]);
}

std::string new_id() {
  static std::mutex m;
  static std::mt19937_64 engine{std::random_device{}()};
  std::lock_guard lock(m);
  return fmt::format("{:016x}", engine());
}

}  // namespace

struct Server::Impl {
  ServerOptions options;
  httplib::Server http;

  mutable std::mutex mutex;
  std::map<std::string, std::shared_ptr<Session>> sessions;
  long starting = 0;  // sessions being built (they count against the cap)
  bool stopping = false;
  std::atomic<bool> running{false}, finished{false};
  std::condition_variable janitor_cv;
  std::thread janitor;

  explicit Impl(ServerOptions o) : options(std::move(o)) {}

  void log(const std::string& line) const {
    if (options.log) std::fprintf(stderr, "odestudy serve: %s\n", line.c_str());
  }

  std::shared_ptr<Session> find(const std::string& id) const {
    std::lock_guard lock(mutex);
    const auto it = sessions.find(id);
    if (it == sessions.end())
      throw HttpError{404, fmt::format("session: unknown session '{}' (closed, or never started); "
                                       "accepted: the id that POST /api/session returned",
                                       id)};
    return it->second;
  }

  std::string start(const nlohmann::json& initial) {
    {
      std::lock_guard lock(mutex);
      if (static_cast<long>(sessions.size()) + starting >= options.limits.max_sessions)
        throw HttpError{503, fmt::format("the server runs at most {} sessions at once (--max-"
                                         "sessions); close another page and try again",
                                         options.limits.max_sessions)};
      ++starting;
    }
    std::shared_ptr<Session> session;
    try {
      session = std::make_shared<Session>(options.limits, initial);
    } catch (...) {
      std::lock_guard lock(mutex);
      --starting;
      throw;
    }
    const std::string id = new_id();
    long count = 0;
    {
      std::lock_guard lock(mutex);
      --starting;
      sessions[id] = session;
      count = static_cast<long>(sessions.size());
    }
    log(fmt::format("session {} started ({} of at most {})", id, count,
                    options.limits.max_sessions));
    return id;
  }

  void close(const std::string& id, const char* why) {
    std::shared_ptr<Session> session;
    long count = 0;
    {
      std::lock_guard lock(mutex);
      const auto it = sessions.find(id);
      if (it == sessions.end()) return;
      session = std::move(it->second);
      sessions.erase(it);
      count = static_cast<long>(sessions.size());
    }
    session->stop();
    log(fmt::format("session {} freed: {} ({} left)", id, why, count));
  }

  // Frees sessions whose stream was never opened.
  void sweep() {
    std::unique_lock lock(mutex);
    while (!stopping) {
      janitor_cv.wait_for(lock, std::chrono::milliseconds(200));
      std::vector<std::string> unclaimed;
      const auto now = std::chrono::steady_clock::now();
      for (const auto& [id, s] : sessions)
        if (!s->stream_attached() && now - s->created() > options.unclaimed_timeout)
          unclaimed.push_back(id);
      lock.unlock();
      for (const auto& id : unclaimed) close(id, "its stream was never opened");
      lock.lock();
    }
  }

  // Runs a handler; turns its failures into the JSON errors of the surface.
  template <class Body>
  static void guarded(httplib::Response& res, const Body& body) {
    try {
      body();
    } catch (const UsageError& e) {
      reply_error(res, 400, e.what());
    } catch (const HttpError& e) {
      reply_error(res, e.status, e.message);
    } catch (const std::exception& e) {
      reply_error(res, 500, fmt::format("internal error: {}", e.what()));
    }
  }

  void routes() {
    http.Get("/api/problems", [](const httplib::Request&, httplib::Response& res) {
      reply(res, 200, app::list_json()["problems"]);
    });
    http.Get("/api/integrators", [](const httplib::Request&, httplib::Response& res) {
      reply(res, 200, app::list_json()["integrators"]);
    });
    http.Get("/api/status", [this](const httplib::Request&, httplib::Response& res) {
      std::lock_guard lock(mutex);
      reply(res, 200,
            {{"sessions", sessions.size()},
             {"max_sessions", options.limits.max_sessions},
             {"max_particles", options.limits.max_particles}});
    });
    http.Post("/api/session", [this](const httplib::Request& req, httplib::Response& res) {
      guarded(res, [&] {
        nlohmann::json initial = request_json(req);
        if (initial.is_object()) initial.erase("session");
        reply(res, 200, {{"session", start(initial)}});
      });
    });
    http.Post("/api/control", [this](const httplib::Request& req, httplib::Response& res) {
      guarded(res, [&] {
        const nlohmann::json body = request_json(req);
        const auto session = find(session_id(body));
        reply(res, 200, {{"setup", session->control(body)}});
      });
    });
    http.Post("/api/close", [this](const httplib::Request& req, httplib::Response& res) {
      guarded(res, [&] {
        const std::string id = session_id(request_json(req));
        find(id);
        close(id, "closed by its page");
        reply(res, 200, {{"closed", id}});
      });
    });
    http.Get("/api/stream", [this](const httplib::Request& req, httplib::Response& res) {
      guarded(res, [&] {
        if (!req.has_param("session"))
          throw UsageError("session: missing; accepted: /api/stream?session=ID");
        const std::string id = req.get_param_value("session");
        const auto session = find(id);
        if (!session->attach_stream())
          throw HttpError{409, fmt::format("session: '{}' has a stream already", id)};
        res.set_header("Cache-Control", "no-cache");
        res.set_chunked_content_provider(
            "text/event-stream",
            [session](std::size_t, httplib::DataSink& sink) {
              const auto text = session->next_events(kStreamPoll);
              if (!text) {
                sink.done();
                return true;
              }
              static const std::string ping = ": ping\n\n";
              const std::string& out = text->empty() ? ping : *text;
              return sink.write(out.data(), out.size());
            },
            [this, id](bool) { close(id, "its stream closed"); });
      });
    });
    http.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
      if (res.status == 404 && res.body.empty())
        reply_error(res, 404, fmt::format("not found: {} {}", req.method, req.path));
    });
    http.set_exception_handler(
        [](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
          try {
            std::rethrow_exception(ep);
          } catch (const std::exception& e) {
            reply_error(res, 500, fmt::format("internal error: {}", e.what()));
          } catch (...) {
            reply_error(res, 500, "internal error");
          }
        });
  }
};

Server::Server(ServerOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {
  // A page that goes away while its stream is written to must not end the process.
  std::signal(SIGPIPE, SIG_IGN);
  const int threads = static_cast<int>(impl_->options.limits.max_sessions) + kSpareThreads;
  impl_->http.new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
  impl_->http.set_keep_alive_timeout(2);
  // Each frame goes out when written: with Nagle's algorithm a frame written while the previous
  // one waits for its (delayed) acknowledgement was held back up to 40 ms, and frames arrived in
  // bursts (gaps of 0 and 40-50 ms at 60 frames a second).
  impl_->http.set_tcp_nodelay(true);
  // A JavaScript MIME type that httplib does not compress: it would brotli three.js (2 MB) at
  // quality 11 for every page load, 12 s here, where sending it over loopback takes a
  // millisecond. (Any JavaScript MIME type serves for module scripts.)
  for (const char* ext : {"js", "mjs"})
    impl_->http.set_file_extension_and_mimetype_mapping(ext, "application/x-javascript");
  if (!impl_->http.set_mount_point("/", impl_->options.web_dir))
    throw UsageError(fmt::format("--web: '{}' is not a directory", impl_->options.web_dir));
  impl_->routes();
}

Server::~Server() {
  stop();
  if (impl_->janitor.joinable()) impl_->janitor.join();
}

int Server::bind() {
  const auto& o = impl_->options;
  errno = 0;
  const int port = o.port == 0 ? impl_->http.bind_to_any_port(o.host)
                               : (impl_->http.bind_to_port(o.host, o.port) ? o.port : -1);
  if (port <= 0)
    throw UsageError(fmt::format("--port: cannot listen on {}:{}{}", o.host, o.port,
                                 errno != 0 ? fmt::format(": {}", std::strerror(errno)) : ""));
  return port;
}

void Server::run() {
  {
    std::lock_guard lock(impl_->mutex);
    if (impl_->stopping) return;
    impl_->janitor = std::thread([this] { impl_->sweep(); });
    impl_->running = true;
  }
  impl_->http.listen_after_bind();
  impl_->finished = true;
}

void Server::stop() {
  std::vector<std::string> ids;
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stopping = true;
    for (const auto& [id, s] : impl_->sessions) ids.push_back(id);
  }
  impl_->janitor_cv.notify_all();
  for (const auto& id : ids) impl_->close(id, "the server stops");
  // httplib's stop() acts only on a listening server: between run()'s start and the listen
  // loop's, wait for it.
  for (int i = 0; i < 5000 && impl_->running && !impl_->finished && !impl_->http.is_running(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  impl_->http.stop();
}

long Server::sessions() const {
  std::lock_guard lock(impl_->mutex);
  return static_cast<long>(impl_->sessions.size());
}

}  // namespace odestudy::serve
