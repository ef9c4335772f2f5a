// semmap replay DIR: posts a recorded sequence into a session, frame by frame, in order.
//
// Resuming relies on the server's frame log, not on a local state file: frame i is posted with
// stamp i / rate, and a frame whose stamp the log holds is not posted again. Ctrl-C lets the
// frame in flight finish (its answer is read). A frame whose answer was lost anyway (a second
// Ctrl-C, a timeout) may still be fused after the log was read; the server refuses its repeat
// with 409, which counts as already there.
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <future>
#include <iostream>
#include <map>
#include <set>

#include "cli.h"
#include "semmap/recording/recording.h"

namespace semmap::cli {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::atomic<bool> g_interrupted{false};

extern "C" void onInterrupt(int) { g_interrupted.store(true); }

/// SIGINT and SIGTERM set the flag once; the handler resets itself, so a second signal stops
/// the process at once.
void catchInterrupts() {
  struct sigaction sa {};
  sa.sa_handler = onInterrupt;
  sa.sa_flags = SA_RESETHAND;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

std::string clock(double seconds) {
  const long s = std::lround(std::max(0.0, seconds));
  char buf[32];
  if (s >= 3600) {
    std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%ld:%02ld", s / 60, s % 60);
  }
  return buf;
}

/// A one-line progress bar on stderr, redrawn at most ten times a second.
class Progress {
 public:
  Progress(std::size_t total, bool enabled) : total_(total), enabled_(enabled) {}

  void update(std::size_t done, bool force = false) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    if (!force && now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double rate = elapsed > 0 ? static_cast<double>(done) / elapsed : 0.0;
    const double left = rate > 0 ? static_cast<double>(total_ - done) / rate : 0.0;
    constexpr int kWidth = 30;
    const int filled =
        total_ == 0 ? kWidth : static_cast<int>(kWidth * static_cast<double>(done) / total_);
    std::fprintf(stderr, "\r[%s%s] %zu/%zu frames  %5.1f frames/s  %s left ",
                 std::string(static_cast<std::size_t>(filled), '#').c_str(),
                 std::string(static_cast<std::size_t>(kWidth - filled), '.').c_str(), done, total_,
                 rate, clock(left).c_str());
    std::fflush(stderr);
  }
  void finish() {
    if (enabled_) std::fprintf(stderr, "\n");
  }

 private:
  std::size_t total_;
  bool enabled_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  std::chrono::steady_clock::time_point last_{};
};

/// The stamps the session's frame log holds.
client::Reply<std::vector<double>> loggedStamps(client::Client& c, const std::string& id) {
  std::vector<double> stamps;
  std::uint32_t after = 0;
  for (;;) {
    auto page = c.frames(id, after, 1000);
    if (!page.ok()) return page.error();
    if (page->empty()) return stamps;
    for (const auto& f : *page) stamps.push_back(f.stamp_s);
    after = page->back().sequence;
  }
}

struct Plan {
  std::vector<std::size_t> post;  ///< positions in the recording to post, in order
  std::size_t no_pose = 0;        ///< frames without a ground-truth pose, never posted
  std::size_t already = 0;        ///< frames the session holds (--resume)
};

/// The recording's options from the command line; the message names a bad flag.
Result<recording::RecordingOptions> recordingOptions(const Args& a, double rate) {
  recording::RecordingOptions o;
  if (a.has("format")) {
    auto f = recording::parseFormat(a.get("format"));
    if (!f.ok()) return f.error();
    o.format = *f;
  }
  o.frame_period_s = 1.0 / rate;
  o.masks_dir = a.get("masks");
  o.instances_dir = a.get("instances");
  o.boxes_dir = a.get("boxes");
  o.box_class = a.get("box-class", o.box_class);
  o.allow_empty = a.has("allow-empty");
  o.camera_yaml = a.get("camera");
  o.association_file = a.get("association");
  o.colour_topic = a.get("color", o.colour_topic);
  o.depth_topic = a.get("depth", o.depth_topic);
  o.camera_info_topic = a.get("camera-info", o.camera_info_topic);
  o.map_frame = a.get("map-frame");
  o.ground_truth_file = a.get("ground-truth");
  if (a.has("labels")) {
    if (a.get("labels") != "scannet" && a.get("labels") != "nyu40") {
      return makeError(ErrorCode::kInvalidArgument, "--labels is scannet or nyu40");
    }
    o.nyu40_labels = a.get("labels") == "nyu40";
  }
  if (a.has("every")) {
    const auto n = parseNumber(a.get("every"));
    if (!n || *n != std::floor(*n) || *n < 1 || *n > 1e6) {
      return makeError(ErrorCode::kInvalidArgument, "--every needs a whole number, at least 1");
    }
    o.every = static_cast<std::size_t>(*n);
  }
  return o;
}

}  // namespace

int replayCommand(Context& ctx) {
  const Args& a = ctx.args;
  if (a.positional.size() != 1) return fail(kUsage, "usage: semmap replay DIR (see --help)");
  const std::string dir = a.positional[0];
  double rate = 30.0;
  if (a.has("rate")) {
    const auto r = parseNumber(a.get("rate"));
    if (!r || *r <= 0) return fail(kUsage, "--rate needs a positive number of frames per second");
    rate = *r;
  }
  std::size_t limit = SIZE_MAX;
  if (a.has("limit")) {
    const auto l = parseNumber(a.get("limit"));
    if (!l || *l != std::floor(*l) || *l < 1 || *l > 1e9) {
      return fail(kUsage, "--limit needs a whole number of frames, at least 1");
    }
    limit = static_cast<std::size_t>(*l);
  }
  recording::DeclaredNoise noise;
  for (const auto& [flag, out] :
       {std::pair{"sigma-m", &noise.sigma_m}, std::pair{"sigma-rad", &noise.sigma_rad}}) {
    if (!a.has(flag)) continue;
    const auto v = parseNumber(a.get(flag));
    if (!v) return fail(kUsage, std::string("--") + flag + " needs a non-negative number");
    *out = *v;
  }
  if (ctx.session_from_env) ctx.session.clear();
  if (!ctx.session.empty() && a.has("name")) {
    return fail(kUsage, "--session and --name exclude each other");
  }

  // The recording first: the whole of it is checked before anything is sent.
  auto options = recordingOptions(a, rate);
  if (!options.ok()) return fail(kUsage, options.error().message);
  std::error_code ec;
  if (!fs::exists(dir, ec)) return fail(kBadInput, dir + " is not a folder or a file");
  auto rec = recording::openRecording(dir, *options);
  if (!rec.ok()) return fail(kBadInput, "recording " + dir + ": " + rec.error().message);
  const recording::RecordingInfo& info = (*rec)->info();
  const std::size_t count = std::min(limit, info.frames);
  if (count == 0) return fail(kBadInput, "recording " + dir + " has no frames");
  if (!ctx.json) {
    std::cerr << "semmap: " << dir << ": " << recording::formatName(info.format) << " recording"
              << (options->format ? "" : " (detected)") << ", " << info.frames << " frames";
    if (info.skipped_no_pose > 0) std::cerr << ", " << info.skipped_no_pose << " without a pose";
    if (info.skipped_no_depth > 0) {
      std::cerr << ", " << info.skipped_no_depth << " colour images without depth";
    }
    if (info.skipped_every > 0) std::cerr << ", " << info.skipped_every << " left out by --every";
    std::cerr << "\n";
  }

  int code = kOk;
  auto c = connect(ctx, code);
  if (!c) return code;

  // The session: given, found by name (to resume), or created.
  std::string id;
  // The folder's own name, also for "." or "seq/".
  fs::path folder = fs::absolute(dir, ec).lexically_normal();
  if (folder.filename().empty()) folder = folder.parent_path();
  const std::string name =
      a.get("name",
            fs::is_regular_file(folder, ec) ? folder.stem().string() : folder.filename().string());
  if (!ctx.session.empty()) {
    auto r = resolveSession(*c, ctx, code);
    if (!r) return code;
    id = *r;
  } else {
    auto list = c->listSessions();
    if (!list.ok()) return fail(list.error(), "listing sessions");
    for (const auto& s : *list) {
      if (s.name != name) continue;
      if (!a.has("resume")) {
        return fail(kFailed, "a session named \"" + name + "\" exists (" + s.id +
                                 "); --resume continues it, --name NAME picks another name");
      }
      if (!id.empty()) {
        return fail(kFailed,
                    "several sessions are named \"" + name + "\"; give one with --session ID");
      }
      id = s.id;
    }
    if (id.empty()) {
      json spec = json::object();
      if (a.has("spec")) {
        auto text = recording::readFile(a.get("spec"));
        if (!text.ok()) return fail(kBadInput, text.error().message);
        spec = json::parse(*text, nullptr, false);
        if (!spec.is_object()) return fail(kBadInput, a.get("spec") + " is not a JSON object");
      }
      spec["name"] = name;
      // A bag's own frame names (the map frame, the camera's frame_id) name the session's.
      const FrameNames defaults;
      if (!spec.contains("frames") &&
          (info.frame_names.map != defaults.map || info.frame_names.sensor != defaults.sensor)) {
        spec["frames"] = {{"map", info.frame_names.map}, {"sensor", info.frame_names.sensor}};
      }
      proto::SessionSpec parsed;
      if (Status st = proto::fromJson(spec, parsed); !st.ok()) {
        return fail(kUsage, "session specification: " + st.error().message);
      }
      auto d = c->createSession(parsed);
      if (!d.ok()) return fail(d.error(), "creating session " + name);
      id = d->id;
    }
  }

  // What to post: every frame with a pose, less those the session holds.
  Plan plan;
  std::set<std::size_t> done;
  auto stamps = loggedStamps(*c, id);
  if (!stamps.ok()) return fail(stamps.error(), "frame log of " + id);
  if (!stamps->empty() && !a.has("resume")) {
    return fail(kFailed, "session " + id + " already holds " + std::to_string(stamps->size()) +
                             " frames; --resume posts only the frames it lacks");
  }
  // The recording's stamps, to find the frames of the log among them.
  std::map<double, std::size_t> position_of;
  for (std::size_t k = 0; k < info.stamps_s.size(); ++k) position_of[info.stamps_s[k]] = k;
  for (const double s : *stamps) {
    auto it = position_of.lower_bound(s - 1e-6);
    if (it == position_of.end() || std::abs(it->first - s) > 1e-6) {
      return fail(kFailed, "session " + id + " holds a frame with stamp " + fixed(s, 6) +
                               ", which is no frame of " + dir +
                               (info.format == recording::RecordingFormat::kTum
                                    ? " at --rate " + fixed(rate, 3)
                                    : std::string()));
    }
    done.insert(it->second);
  }
  plan.no_pose = info.skipped_no_pose;
  for (std::size_t i = 0; i < count; ++i) {
    if (done.count(i) != 0) {
      ++plan.already;
    } else {
      plan.post.push_back(i);
    }
  }

  catchInterrupts();
  Progress progress(plan.post.size(), !a.has("no-progress") && ::isatty(2) == 1 && !ctx.json);
  // Frames are read in order, one at a time: those the session holds are passed over.
  std::size_t cursor = 0;
  recording::Recording& recording = **rec;
  auto load = [&](std::size_t i) -> Result<recording::FrameMessage> {
    for (; cursor < i; ++cursor) {
      auto skipped = recording.skip();
      if (!skipped.ok()) return skipped.error();
    }
    auto frame = recording.next();
    if (!frame.ok()) return frame.error();
    ++cursor;
    if (!*frame) return makeError(ErrorCode::kOutOfRange, "the recording ended early");
    return recording::frameMessage(**frame, noise);
  };
  const auto start = std::chrono::steady_clock::now();
  std::size_t posted = 0;
  std::size_t failed = 0;
  std::size_t repeats = 0;  // refused as repeats (409): already in the session
  std::uint32_t objects = 0;
  std::future<Result<recording::FrameMessage>> next;
  if (!plan.post.empty()) next = std::async(std::launch::async, load, plan.post[0]);
  for (std::size_t k = 0; k < plan.post.size() && !g_interrupted.load(); ++k) {
    const std::size_t i = plan.post[k];
    auto m = next.get();
    // The next frame is read from disk while this one is on the wire.
    if (k + 1 < plan.post.size()) next = std::async(std::launch::async, load, plan.post[k + 1]);
    if (!m.ok()) {
      progress.finish();
      return fail(kBadInput, "frame " + std::to_string(i) + ": " + m.error().message);
    }
    client::FrameParts parts{m->meta, m->colour, m->depth, "", m->masks};
    auto ack = c->postFrame(id, parts);
    if (!ack.ok() && ack.error().status == 409) {
      // The session holds this stamp: an earlier run's frame whose answer was lost (the server
      // finished it after that run stopped). It is in the map once.
      ++plan.already;
      ++repeats;
    } else if (!ack.ok()) {
      if (ack.error().transport || !a.has("keep-going")) {
        progress.finish();
        if (next.valid()) next.wait();
        const int rc = fail(ack.error(), "frame " + std::to_string(i) + " of " + dir);
        std::cerr << "semmap: " << posted << " frames were posted; --resume continues\n";
        return rc;
      }
      ++failed;
      std::cerr << "\nsemmap: frame " << i << " refused: " << ack.error().message << "\n";
    } else {
      ++posted;
    }
    progress.update(posted + failed + repeats);
  }
  if (next.valid()) next.wait();
  progress.update(posted + failed + repeats, true);
  progress.finish();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const bool interrupted = g_interrupted.load();
  if (auto d = c->session(id); d.ok()) objects = d->objects;
  if (ctx.json) {
    std::cout << json{{"session", id},
                      {"posted", posted},
                      {"failed", failed},
                      {"already_in_session", plan.already},
                      {"without_pose", plan.no_pose},
                      {"interrupted", interrupted},
                      {"seconds", seconds},
                      {"frames_per_s", seconds > 0 ? static_cast<double>(posted) / seconds : 0.0},
                      {"objects", objects}}
                     .dump(2)
              << "\n";
  } else {
    std::cout << "session " << id << ": posted " << posted << " frames in " << fixed(seconds, 1)
              << " s (" << fixed(seconds > 0 ? static_cast<double>(posted) / seconds : 0.0, 1)
              << " frames/s)";
    if (plan.already > 0) std::cout << ", " << plan.already << " already there";
    if (plan.no_pose > 0) std::cout << ", " << plan.no_pose << " without a pose skipped";
    if (failed > 0) std::cout << ", " << failed << " refused";
    std::cout << "; " << objects << " objects\n";
  }
  if (interrupted) {
    std::cerr << "semmap: interrupted; run the same command with --resume to post the "
              << plan.post.size() - posted - failed - repeats << " frames left\n";
    return kInterrupted;
  }
  return failed > 0 ? kFailed : kOk;
}

namespace {

// The pose of every frame of a recorded frame's chain of edges, in the first edge's parent.
std::map<std::string, Eigen::Isometry3d> chainPoses(const std::vector<FrameEdge>& edges) {
  std::map<std::string, Eigen::Isometry3d> poses;
  if (edges.empty()) return poses;
  poses[edges.front().parent] = Eigen::Isometry3d::Identity();
  for (const FrameEdge& e : edges) {
    const auto parent = poses.find(e.parent);
    if (parent != poses.end()) poses[e.child] = parent->second * e.T_parent_child;
  }
  return poses;
}

double yawOf(const Eigen::Isometry3d& T) {
  const Eigen::Vector3d x = T.linear().col(0);
  return std::atan2(x.y(), x.x());
}

}  // namespace

int localizeCommand(Context& ctx) {
  const Args& a = ctx.args;
  if (a.positional.size() != 1 || !a.has("frame")) {
    return fail(kUsage, "usage: semmap localize DIR|FILE.bag --frame N (see --help)");
  }
  const auto n = parseNumber(a.get("frame"));
  if (!n || *n != std::floor(*n) || *n > 1e9) return fail(kUsage, "--frame needs a frame number");
  std::optional<std::pair<double, double>> offset;  // metres, degrees
  if (a.has("prior-offset")) {
    const std::string text = a.get("prior-offset");
    const auto comma = text.find(',');
    const auto m = parseNumber(text.substr(0, comma));
    const auto deg = comma == std::string::npos ? std::optional<double>(0.0)
                                                : parseNumber(text.substr(comma + 1));
    if (!m || !deg) return fail(kUsage, "--prior-offset needs METRES[,DEGREES]");
    offset = std::make_pair(*m, *deg);
  }
  auto options = recordingOptions(a, 30.0);
  if (!options.ok()) return fail(kUsage, options.error().message);
  options->allow_empty = true;  // a session with a 2D segmenter finds the frame's objects
  auto rec = recording::openRecording(a.positional[0], *options);
  if (!rec.ok()) return fail(kBadInput, rec.error().message);
  for (std::size_t i = 0; i < static_cast<std::size_t>(*n); ++i) {
    auto skipped = (*rec)->skip();
    if (!skipped.ok()) return fail(kBadInput, skipped.error().message);
    if (!*skipped)
      return fail(kBadInput, "the recording has only " + std::to_string(i) + " frames");
  }
  auto frame = (*rec)->next();
  if (!frame.ok()) return fail(kBadInput, frame.error().message);
  if (!*frame) return fail(kBadInput, "the recording has only " + a.get("frame") + " frames");
  auto m = recording::frameMessage(**frame);
  if (!m.ok()) return fail(kBadInput, m.error().message);
  const auto truth = chainPoses((*frame)->transforms);
  const FrameNames names;
  std::optional<proto::LocalizePrior> prior;
  if (offset) {
    // The recording's pose of base_footprint, moved by the offset along x and turned by it.
    const auto base = truth.find(names.base_footprint);
    if (base == truth.end())
      return fail(kBadInput, "the frame has no recorded base pose to offset");
    prior.emplace();
    prior->pose = base->second;
    prior->pose.translation().x() += offset->first;
    prior->pose.linear() =
        Eigen::AngleAxisd(offset->second * M_PI / 180.0, Eigen::Vector3d::UnitZ()) *
        base->second.linear();
    const double s_m = std::max(offset->first, 0.05);
    const double s_rad = std::max(offset->second, 2.0) * M_PI / 180.0;
    for (int i = 0; i < 6; ++i) {
      prior->covariance[static_cast<std::size_t>(i * 7)] = i < 3 ? s_m * s_m : s_rad * s_rad;
    }
  }
  Target t = target(ctx);
  if (!t.client) return t.exit_code;
  client::FrameParts parts{m->meta, m->colour, m->depth, "", m->masks};
  auto l = t.client->localize(t.id, parts, prior);
  if (!l.ok()) return fail(l.error(), "localize");
  if (ctx.json) {
    printJson(proto::toJson(*l));
    return kOk;
  }
  if (l->hypotheses.empty()) {
    std::cout << "no hypothesis (" << l->matched << " of " << l->detections
              << " detections matched an object)\n";
    return kFailed;
  }
  const proto::LocalizeHypothesis& best = l->hypotheses[0];
  std::cout << l->frame << " at " << vec3(best.pose.translation().cast<float>()) << " yaw "
            << fixed(yawOf(best.pose) * 180.0 / M_PI, 1) << " deg, score " << fixed(best.score, 2)
            << (l->accepted ? ", accepted" : ", not accepted")
            << (l->ambiguous ? ", ambiguous" : "") << " (" << l->hypotheses.size()
            << " hypotheses, " << fixed(l->total_ms, 0) << " ms)\n";
  if (const auto known = truth.find(l->frame); known != truth.end()) {
    const double e_m = (best.pose.translation() - known->second.translation()).norm();
    const double e_deg =
        Eigen::AngleAxisd(best.pose.linear().transpose() * known->second.linear()).angle() * 180.0 /
        M_PI;
    std::cout << "error against the recording's pose: " << fixed(e_m * 100.0, 1) << " cm, "
              << fixed(e_deg, 2) << " deg\n";
  }
  std::vector<std::vector<std::string>> rows;
  for (const proto::LocalizeMatch& match : best.matches) {
    rows.push_back({std::to_string(match.instance), match.class_name, std::to_string(match.object),
                    fixed(match.residual_m * 100.0, 1)});
  }
  printTable(std::cout, {"detection", "class", "object", "residual_cm"}, rows);
  return l->accepted ? kOk : kFailed;
}

}  // namespace semmap::cli
