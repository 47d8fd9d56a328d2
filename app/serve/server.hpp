// The HTTP surface of odestudy serve (cpp-httplib), above the sessions (session.hpp) like any
// other driver above the integrators:
//
//   GET  /                        the page, web/index.html, and its files from web/ (three.js
//                                 from web/node_modules, installed by `npm ci` in web/)
//   GET  /api/problems            the problems, as `odestudy list --json` lists them
//   GET  /api/integrators         the integrators, likewise
//   GET  /api/status              {"sessions", "max_sessions", "max_particles"}
//   POST /api/session             starts a simulation; body: optional controls -> {"session": id}
//   GET  /api/stream?session=ID   its scenes and frames as Server-Sent Events; one stream per
//                                 session, and the session is freed when the stream closes
//   POST /api/control             {"session": ID, controls...} -> {"setup": {...}}
//   POST /api/close               {"session": ID}: frees the session at once
//
// Errors are {"error": "<one line>"}: 400 for a bad request, with the command line's message
// for a bad value; 404 for an unknown session or path; 409 for a second stream of a session;
// 503 over the session cap. A bad request never stops the server or another session. A
// session whose page never opens its stream is freed after unclaimed_timeout.
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include "app/serve/session.hpp"

namespace odestudy::serve {

struct ServerOptions {
  std::string host = "127.0.0.1";
  int port = 8765;  // 0: any free port
  std::string web_dir;
  Limits limits;
  std::chrono::milliseconds unclaimed_timeout{10000};
  bool log = true;  // one line on stderr per session started and freed
};

class Server {
 public:
  explicit Server(ServerOptions options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Binds the socket and returns the port; throws app::UsageError naming --host/--port.
  int bind();
  // Serves until stop().
  void run();
  // Frees every session and ends run(); callable from any thread.
  void stop();
  long sessions() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace odestudy::serve
