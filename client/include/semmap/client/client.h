#pragma once
// semmap::client::Client: typed calls for every route of semmapd's API (proto/openapi.yaml).
//
// Answers are values: Reply<T> holds a T or an ApiError with the HTTP status and the server's
// error code and message. Idempotent calls (GET, PUT, DELETE) are retried with exponential
// backoff when the server answers 503 or the connection fails; a POST is retried only when the
// server answered 503 (it refused the request and changed nothing) or the request could not be
// sent whole, never when its answer was lost, so that no frame is ever posted twice.
// Connections use TCP_NODELAY and keep-alive.
//
// One Client holds one connection and is not safe for concurrent calls; use one per thread.
// Its header needs neither httplib nor PCL nor OpenCV.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "semmap/core/result.h"
#include "semmap/geometry/camera.h"
#include "semmap/geometry/frame_tree.h"
#include "semmap/proto/event.h"
#include "semmap/proto/frame.h"
#include "semmap/proto/language.h"
#include "semmap/proto/localize.h"
#include "semmap/proto/query.h"
#include "semmap/proto/segment.h"
#include "semmap/proto/session.h"

namespace semmap::client {

using nlohmann::json;

/// What a call that failed says.
struct ApiError {
  int status = 0;          ///< HTTP status; 0 when no answer came (see transport)
  std::string code;        ///< the server's code ("not_found", ...) or the transport's
  std::string message;     ///< the server's message, or what went wrong on the way
  bool transport = false;  ///< the server could not be reached or the connection broke
  /// A phrase's error: the word not understood (with suggestions) or the part that found nothing.
  std::optional<proto::PhraseProblem> phrase;
};

template <typename T>
using Reply = Result<T, ApiError>;
using Done = BasicStatus<ApiError>;

struct Options {
  /// http://host:port, or several separated by commas (the replicas of a fleet): a refused
  /// connection moves the client to the next one.
  std::string server = "http://127.0.0.1:8080";
  std::string token;  ///< bearer token; empty for none
  double connect_timeout_s = 5.0;
  double timeout_s = 60.0;  ///< read and write timeout of one request
  int max_attempts = 5;     ///< of a retried call, the first included
  double backoff_initial_s = 0.1;
  double backoff_max_s = 2.0;
};

// The answers are the API's wire forms, shared with the server (proto/).
using proto::ClassCount;
using proto::ClassInfo;
using proto::Event;
using proto::FrameLogEntry;
using proto::FrameParts;
using proto::FrameRecord;
using proto::Goal;
using proto::GridInfo;
using proto::ImportAnswer;
using proto::Nearest;
using proto::Object;
using proto::ObjectList;
using proto::PhraseAnswer;
using proto::PhraseGoal;
using proto::PointAnswer;
using proto::Region;
using proto::SessionDetails;
using proto::SessionSummary;
using proto::TrajectoryPose;
/// The answer of a posted frame.
using FrameAck = proto::FrameAnswer;

struct MapQuery {
  std::string format = "ot";           ///< ot, bt, ply, json or voxels (the viewer's binary pages)
  std::string after;                   ///< voxels: the previous page's "next" cursor
  std::optional<std::uint32_t> limit;  ///< voxels: the most cells in the page
  std::string class_name;              ///< empty: every class
  std::optional<Aabb> box;
  std::optional<double> min_probability;
};

struct ObjectQuery {
  std::string class_name;
  std::optional<double> min_confidence;
  std::optional<Aabb> box;
};

struct GoalQuery {
  std::string class_name;               ///< the nearest object of this class, or
  std::optional<std::uint32_t> object;  ///< this object
  std::optional<Eigen::Vector3f> from;  ///< default: the robot's last pose
};

/// A stateless segmentation (POST /v1/segment).
struct SegmentRequest {
  std::string depth;   ///< 16-bit PNG or 32-bit float TIFF
  std::string colour;  ///< optional
  PinholeIntrinsics intrinsics;
  std::string mask;  ///< instance-id PNG; empty when the instances carry COCO RLE masks
  json instances = json::array();
  json options = json::object();  ///< SegmentOptions
};

class Client {
 public:
  /// Fails when options.server is not an http://host[:port] URL.
  static Result<Client> connect(const Options& options);

  Client(Client&&) noexcept;
  Client& operator=(Client&&) noexcept;
  ~Client();

  const Options& options() const { return options_; }

  // Service
  Done health();
  Reply<std::string> metrics();  ///< Prometheus text
  Reply<std::vector<ClassInfo>> classes();
  Reply<std::vector<std::string>> methods();  ///< 3D segmentation methods

  // Sessions
  Reply<SessionDetails> createSession(const proto::SessionSpec& spec);
  Reply<std::vector<SessionSummary>> listSessions();
  Reply<SessionDetails> session(const std::string& id);
  Done deleteSession(const std::string& id);
  /// A new session fusing the kept raw frames of session `id` again under `spec`.
  Reply<SessionDetails> replaySession(const std::string& id, const proto::SessionSpec& spec);

  // Frame tree and grid
  Done putTransforms(const std::string& id, const std::vector<FrameEdge>& edges);
  Reply<std::vector<FrameEdge>> transforms(const std::string& id);
  /// A map_server YAML and its image (PGM or PNG).
  Reply<GridInfo> putGrid(const std::string& id, const std::string& yaml, const std::string& image);
  Reply<std::string> gridYaml(const std::string& id);
  Reply<std::string> gridImage(const std::string& id);

  // Frames
  Reply<FrameAck> postFrame(const std::string& id, const FrameParts& parts);
  /// Where the frame was taken in the session's map, from the objects it sees (the map is not
  /// changed); the frame's own pose edges are not used, a prior is. 422 when too few objects
  /// match.
  Reply<proto::Localization> localize(const std::string& id, const FrameParts& parts,
                                      const std::optional<proto::LocalizePrior>& prior = {});
  Reply<std::vector<FrameLogEntry>> frames(const std::string& id, std::uint32_t after = 0,
                                           std::uint32_t limit = 1000);
  /// The frame log's record of one frame.
  Reply<FrameRecord> frame(const std::string& id, std::uint32_t sequence);
  Reply<std::vector<TrajectoryPose>> trajectory(const std::string& id);

  // Map
  Reply<std::string> exportMap(const std::string& id, const MapQuery& query = {});
  /// An OctoMap .ot or .bt; cells without a class take default_class (empty: the server's).
  Reply<ImportAnswer> importMap(const std::string& id, const std::string& bytes,
                                const std::string& default_class = "");

  // Queries
  Reply<ObjectList> objects(const std::string& id, const ObjectQuery& query = {});
  Reply<Object> object(const std::string& id, std::uint32_t object_id);
  /// from: default the robot's last pose.
  Reply<Nearest> nearest(const std::string& id, const std::string& class_name,
                         const std::optional<Eigen::Vector3f>& from = std::nullopt,
                         std::optional<double> min_confidence = std::nullopt);
  Reply<Goal> goal(const std::string& id, const GoalQuery& query);
  Reply<PointAnswer> at(const std::string& id, const Eigen::Vector3f& point);

  // Goals in words
  /// Replaces the session's named regions (an empty list removes them); answers them with their
  /// names canonical.
  Reply<std::vector<Region>> putRegions(const std::string& id, const std::vector<Region>& regions);
  Reply<std::vector<Region>> regions(const std::string& id);
  /// What a phrase ("the cup on the table in the kitchen") denotes, best first, with its parse;
  /// spoken from `from`, default the robot's last pose. A word not understood is a 400 whose
  /// ApiError::phrase names it with suggestions; a phrase that denotes nothing is a 404.
  Reply<PhraseAnswer> ask(const std::string& id, const std::string& phrase,
                          const std::optional<Eigen::Vector3f>& from = std::nullopt);
  /// A goal pose next to the phrase's first object, or inside the region it names.
  Reply<PhraseGoal> goal(const std::string& id, const std::string& phrase,
                         const std::optional<Eigen::Vector3f>& from = std::nullopt);

  /// Reads the session's event stream, calling on_event for each event until it returns false,
  /// the stream ends or the connection breaks. last_event_id resumes after that event. Not
  /// retried: the caller decides whether to subscribe again.
  Done events(const std::string& id, const std::function<bool(const Event&)>& on_event,
              const std::string& last_event_id = "");

  // Stateless segmentation (POST /v1/segment) and the built-in demo frames.
  Reply<proto::Segmentation> segment(const SegmentRequest& request);
  Reply<proto::Segmentation> demoSegmentation(int frame, const std::string& method = "");

  struct Impl;  ///< the connection; defined in client.cpp

 private:
  explicit Client(Options options, std::unique_ptr<Impl> impl);

  Options options_;
  std::unique_ptr<Impl> impl_;
};

/// "a,b,c" formatting used in query parameters, with enough digits to round-trip a float.
using proto::boxParam;
using proto::pointParam;

}  // namespace semmap::client
