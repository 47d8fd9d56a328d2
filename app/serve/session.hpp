// One simulation of odestudy serve: its own problem (wrapped for dragging, drag.hpp), its own
// integrator and its own thread, which advances the run a frame at a time and publishes the
// frames for the page's event stream.
//
// Controls (one JSON object, every key optional; validated as a whole before anything changes,
// with the command line's one-line messages):
//   problem, set {name: value}     --problem, --set: `problem` starts from the problem's defaults
//                                  and the given set; `set` alone merges into the current one
//                                  (null restores a default)
//   integrator, opt {name: value}  --integrator, --opt, likewise
//   dt                             --dt, the step h
//   substeps                       steps per frame (fixed mode)
//   realtime                       substeps chosen each frame so that simulated time keeps up
//                                  with wall time (as far as one frame's compute budget allows)
//   fps                            frames per second the thread aims at
//   paused, step                   stop stepping; take `step` steps (pauses)
//   reset                          back to the initial state, t = 0, status ok
//   drag {particle, target: [x, y, z]} or null   hold a particle at a target, or let go
// A new problem keeps the current positions and velocities when its state has the same size
// (a stiffness slider does not restart the cloth), and starts from its initial state otherwise.
// A diverged or failed run stays so (its last finite frame on screen, no NaN sent) until reset.
//
// Frames (SSE "frame" events, JSON): t, step, h, status, message, diverged_at, energy, energy0,
// steps taken in the frame with the right-hand-side evaluations, Jacobians, Newton and CG
// iterations per step, wall time per simulated second (frame clock) and compute time per
// simulated second, the predicted h_max, the drag, and the positions as base64 of little-endian
// float32 x0 y0 z0 x1 ... . Scenes ("scene" events) come first and after every change of
// setup: the setup with all values, the geometry (scene.hpp), the fastest mode and the
// predicted limit of every integrator.
#pragma once

#include <nlohmann/json.hpp>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "app/serve/drag.hpp"
#include "app/serve/scene.hpp"
#include "odestudy/analysis/driver.hpp"

namespace odestudy::serve {

struct Limits {
  long max_sessions = 4;
  long max_particles = 4096;  // the cloth up to n = 64
};

// The setup as typed, in the command line's terms.
struct Setup {
  std::string problem = "cloth";
  std::map<std::string, std::string> set = {{"n", "32"}};
  std::string integrator = "symplectic-euler";
  std::map<std::string, std::string> opt;
  std::string dt = "1.5e-4";
};

class Session {
 public:
  // Applies `initial` (controls, as for control()) over the default setup and starts the
  // thread; throws app::UsageError for a bad control.
  Session(const Limits& limits, const nlohmann::json& initial);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  // Validates and queues a control object (its "session" key is the caller's); throws
  // app::UsageError with the one-line message, leaving the session as it was. Returns the
  // setup after the change.
  nlohmann::json control(const nlohmann::json& c);

  // The next text for the event stream: the newest scene not yet sent (if any) and the newest
  // frame not yet sent, as SSE events. Waits up to `timeout`; "" when nothing came, nullopt
  // once the session has ended.
  std::optional<std::string> next_events(std::chrono::milliseconds timeout);
  // Claims the event stream; false if it is claimed already.
  bool attach_stream();
  bool stream_attached() const;
  std::chrono::steady_clock::time_point created() const { return created_; }
  // Ends the thread and the stream.
  void stop();

 private:
  struct Change;
  struct Frame;
  struct Simulation;

  // Builds and validates what c asks for over the current setup (next: the setup after it).
  std::unique_ptr<Change> prepare(const nlohmann::json& c, Setup& next) const;
  void commit(const Change& change, Setup next);
  void run();
  void publish_scene(const nlohmann::json& event);
  // Publishes the SSE text of a frame; text gets a buffer to reuse.
  void publish_frame(std::string& text);

  const Limits limits_;
  const std::chrono::steady_clock::time_point created_ = std::chrono::steady_clock::now();

  // The setup of the last accepted control, a second instance of its problem (for the checks
  // of later controls: applicability, particles, pins) and its fastest mode.
  mutable std::mutex control_mutex_;
  Setup setup_;
  std::shared_ptr<const Scene> scene_;
  std::shared_ptr<const Problem> reference_;
  FastestMode mode_;

  // Changes handed to the thread, in order.
  std::mutex change_mutex_;
  std::condition_variable change_cv_;
  std::deque<std::unique_ptr<Change>> changes_;
  bool stopping_ = false;

  // The newest scene and frame for the stream, as SSE events.
  mutable std::mutex out_mutex_;
  std::condition_variable out_cv_;
  std::string scene_event_, frame_event_;
  long scene_seq_ = 0, frame_seq_ = 0;
  long sent_scene_ = 0, sent_frame_ = 0;
  bool attached_ = false, ended_ = false;

  std::unique_ptr<Simulation> sim_;  // touched by the thread only
  std::thread thread_;
};

// The JSON value of a control as the command line would have typed it: strings as they are,
// numbers in shortest round-trip form, booleans as true/false, anything else as JSON text.
std::string control_text(const nlohmann::json& v);

}  // namespace odestudy::serve
