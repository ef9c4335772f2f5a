#include "config.h"

#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "semmap/core/class_registry.h"
#include "store/open_store.h"

namespace semmap::server {

namespace {

Error bad(const std::string& m) { return makeError(ErrorCode::kInvalidArgument, m); }

// One option: its flag (without --), the JSON key, and how to set it from text.
struct Option {
  const char* name;
  const char* help;
  std::function<Status(ServerConfig&, const std::string&)> set;
};

Status toLong(const std::string& text, long lo, long hi, const char* name, long& out) {
  char* end = nullptr;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || end != text.c_str() + text.size() || v < lo || v > hi) {
    return bad(std::string(name) + " must be an integer in [" + std::to_string(lo) + ", " +
               std::to_string(hi) + "]");
  }
  out = v;
  return {};
}

const std::vector<Option>& options() {
  static const std::vector<Option> o = {
      {"host", "address to listen on (default 127.0.0.1: this machine only)",
       [](ServerConfig& c, const std::string& v) -> Status {
         if (v.empty()) return bad("host must not be empty");
         c.host = v;
         return {};
       }},
      {"port", "TCP port (default 8080; 0 = any free port, logged at start)",
       [](ServerConfig& c, const std::string& v) -> Status {
         long p = 0;
         if (Status s = toLong(v, 0, 65535, "port", p); !s.ok()) return s;
         c.port = static_cast<int>(p);
         return {};
       }},
      {"token",
       "bearer token every request but /healthz must carry (default: none; also "
       "SEMMAP_TOKEN)",
       [](ServerConfig& c, const std::string& v) -> Status {
         c.http.token = v;
         return {};
       }},
      {"data-dir", "directory of the SQLite database semmap.db (default ./semmap-data)",
       [](ServerConfig& c, const std::string& v) -> Status {
         if (v.empty()) return bad("data-dir must not be empty");
         c.service.data_dir = v;
         return {};
       }},
      {"store",
       "where sessions are kept: sqlite:PATH, or a PostgreSQL connection URI such as "
       "postgresql://semmap@127.0.0.1:5432/semmap (default sqlite:DATA_DIR/semmap.db)",
       [](ServerConfig& c, const std::string& v) -> Status {
         if (Status s = checkStoreSpec(v); !s.ok()) return s;
         c.service.store = v;
         return {};
       }},
      {"sync",
       "full (survives power loss) or normal (survives a crash of the process); "
       "default full",
       [](ServerConfig& c, const std::string& v) -> Status {
         if (v == "full") {
           c.service.sync = SyncMode::kFull;
         } else if (v == "normal") {
           c.service.sync = SyncMode::kNormal;
         } else {
           return bad("sync must be full or normal");
         }
         return {};
       }},
      {"max-body-mb", "largest request body in MiB (default 64)",
       [](ServerConfig& c, const std::string& v) -> Status {
         long mb = 0;
         if (Status s = toLong(v, 1, 4096, "max-body-mb", mb); !s.ok()) return s;
         c.http.max_body_bytes = static_cast<std::size_t>(mb) << 20;
         return {};
       }},
      {"max-image-pixels", "largest posted image in pixels (default 16777216 = 4096 x 4096)",
       [](ServerConfig& c, const std::string& v) -> Status {
         long px = 0;
         if (Status s = toLong(v, 1, 1L << 28, "max-image-pixels", px); !s.ok()) return s;
         c.service.limits.max_image_pixels = static_cast<std::uint64_t>(px);
         return {};
       }},
      {"max-instances", "most instances in one frame (default 256)",
       [](ServerConfig& c, const std::string& v) -> Status {
         long n = 0;
         if (Status s = toLong(v, 1, 65535, "max-instances", n); !s.ok()) return s;
         c.service.limits.max_instances = static_cast<std::size_t>(n);
         return {};
       }},
      {"replica-id",
       "makes this semmapd a replica of a fleet sharing the PostgreSQL --store; unique in "
       "the fleet (default: none, one server owning every session)",
       [](ServerConfig& c, const std::string& v) -> Status {
         if (v.empty() || v.size() > 64 ||
             v.find_first_not_of(
                 "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_.") !=
                 std::string::npos) {
           return bad("replica-id must be 1 to 64 letters, digits, '-', '_' or '.'");
         }
         c.service.cluster.replica_id = v;
         return {};
       }},
      {"advertise-url", "where the other replicas reach this one (default http://HOST:PORT)",
       [](ServerConfig& c, const std::string& v) -> Status {
         if (v.rfind("http://", 0) != 0 || v.size() <= 7) {
           return bad("advertise-url must be http://host:port");
         }
         c.service.cluster.url = v;
         return {};
       }},
      {"lease-ms",
       "a replica's lease on a session lasts this long from its last renewal "
       "(default 10000)",
       [](ServerConfig& c, const std::string& v) -> Status {
         long n = 0;
         if (Status s = toLong(v, 200, 3600000, "lease-ms", n); !s.ok()) return s;
         c.service.cluster.lease_s = static_cast<double>(n) / 1000.0;
         return {};
       }},
      {"renew-ms", "how often a replica renews its leases (default 2000)",
       [](ServerConfig& c, const std::string& v) -> Status {
         long n = 0;
         if (Status s = toLong(v, 50, 3600000, "renew-ms", n); !s.ok()) return s;
         c.service.cluster.renew_s = static_cast<double>(n) / 1000.0;
         return {};
       }},
      {"max-sessions",
       "sessions a replica holds before it sends take-overs to a less loaded replica "
       "(default 0: no limit)",
       [](ServerConfig& c, const std::string& v) -> Status {
         long n = 0;
         if (Status s = toLong(v, 0, 1000000, "max-sessions", n); !s.ok()) return s;
         c.service.cluster.max_sessions = static_cast<int>(n);
         return {};
       }},
      {"queue-frames",
       "frames accepted but not yet answered before new ones get 503 "
       "(default 16)",
       [](ServerConfig& c, const std::string& v) -> Status {
         long n = 0;
         if (Status s = toLong(v, 1, 4096, "queue-frames", n); !s.ok()) return s;
         c.service.queue_frames = static_cast<int>(n);
         return {};
       }},
      {"frame-workers",
       "threads that decode and fuse frames; sessions run in parallel on them "
       "(default 2)",
       [](ServerConfig& c, const std::string& v) -> Status {
         long n = 0;
         if (Status s = toLong(v, 1, 256, "frame-workers", n); !s.ok()) return s;
         c.service.frame_workers = static_cast<int>(n);
         return {};
       }},
      {"frame-nice",
       "nice value of the frame workers, 0 to 19: higher keeps queries fast while "
       "frames are fused (default 10)",
       [](ServerConfig& c, const std::string& v) -> Status {
         long n = 0;
         if (Status s = toLong(v, 0, 19, "frame-nice", n); !s.ok()) return s;
         c.service.frame_nice = static_cast<int>(n);
         return {};
       }},
      {"threads", "HTTP request threads, besides those of the event streams (default 16)",
       [](ServerConfig& c, const std::string& v) -> Status {
         long n = 0;
         if (Status s = toLong(v, 4, 1024, "threads", n); !s.ok()) return s;
         c.http.threads = static_cast<int>(n);
         return {};
       }},
      {"max-event-streams",
       "event streams open at once, each with a thread of its own; more get 503 (default 32)",
       [](ServerConfig& c, const std::string& v) -> Status {
         long n = 0;
         if (Status s = toLong(v, 0, 4096, "max-event-streams", n); !s.ok()) return s;
         c.http.max_event_streams = static_cast<int>(n);
         return {};
       }},
      {"web-root",
       "directory of the built web viewer, served at / (default: ../share/semmap/web beside "
       "the executable's directory, when built; none: no viewer)",
       [](ServerConfig& c, const std::string& v) -> Status {
         if (v.empty()) return bad("web-root must not be empty (none: no viewer)");
         if (v != "none" &&
             !std::filesystem::is_regular_file(std::filesystem::path(v) / "index.html")) {
           return bad("web-root " + v +
                      " has no index.html (build the viewer: cmake --build "
                      "BUILD --target semmap_web)");
         }
         c.web_root = v;
         return {};
       }},
      {"dnn-threads",
       "threads one 2D segmentation (an ONNX model) may use; 0 = every core (default 1)",
       [](ServerConfig& c, const std::string& v) -> Status {
         long n = 0;
         if (Status s = toLong(v, 0, 256, "dnn-threads", n); !s.ok()) return s;
         c.service.dnn_threads = static_cast<int>(n);
         return {};
       }},
      {"log-requests", "true or false: one JSON line per request on stdout (default true)",
       [](ServerConfig& c, const std::string& v) -> Status {
         if (v != "true" && v != "false") return bad("log-requests must be true or false");
         c.http.log_requests = v == "true";
         return {};
       }},
  };
  return o;
}

const Option* findOption(const std::string& name) {
  for (const Option& o : options()) {
    if (name == o.name) return &o;
  }
  return nullptr;
}

// One entry of "segmenters": {"model": "yolo11n-seg.onnx", "layout": "yolov8-seg", ...}. A
// relative model path is taken from the configuration file's folder.
Status readSegmenter(const std::string& name, const nlohmann::json& j,
                     const std::filesystem::path& base, OnnxSegmenterOptions& o) {
  const std::string w = "segmenters." + name;
  if (!j.is_object()) return bad(w + " must be an object");
  static const char* const kKeys[] = {"model",
                                      "layout",
                                      "input_width",
                                      "input_height",
                                      "classes",
                                      "score_threshold",
                                      "nms_threshold",
                                      "mask_threshold",
                                      "max_instances",
                                      "min_area_px",
                                      "ignore_classes",
                                      "mean",
                                      "std"};
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool known = false;
    for (const char* k : kKeys) known = known || it.key() == k;
    if (!known) return bad(w + ": unknown key \"" + it.key() + "\"");
  }
  if (!j.contains("model") || !j["model"].is_string()) return bad(w + ".model must be a path");
  std::filesystem::path model = j["model"].get<std::string>();
  o.model_path = (model.is_relative() ? base / model : model).lexically_normal().string();
  if (j.contains("layout")) {
    auto layout = j["layout"].is_string() ? parseOnnxLayout(j["layout"].get<std::string>())
                                          : Result<OnnxLayout>(bad("not a string"));
    if (!layout.ok()) return bad(w + ".layout: " + layout.error().message);
    o.layout = *layout;
  }
  for (auto [key, out] : {std::pair<const char*, int*>{"input_width", &o.input_width},
                          {"input_height", &o.input_height},
                          {"max_instances", &o.max_instances},
                          {"min_area_px", &o.min_area_px}}) {
    if (!j.contains(key)) continue;
    if (!j[key].is_number_integer() || j[key].get<long long>() < 0 ||
        j[key].get<long long>() > 1000000) {
      return bad(w + "." + key + " must be a non-negative integer");
    }
    *out = j[key].get<int>();
  }
  for (auto [key, out] : {std::pair<const char*, float*>{"score_threshold", &o.score_threshold},
                          {"nms_threshold", &o.nms_threshold},
                          {"mask_threshold", &o.mask_threshold}}) {
    if (!j.contains(key)) continue;
    if (!j[key].is_number()) return bad(w + "." + key + " must be a number");
    *out = j[key].get<float>();
  }
  for (auto [key, out] : {std::pair<const char*, std::vector<std::string>*>{"classes", &o.classes},
                          {"ignore_classes", &o.ignore_classes}}) {
    if (!j.contains(key)) continue;
    if (!j[key].is_array()) return bad(w + "." + key + " must be an array of class names");
    out->clear();
    for (const auto& c : j[key]) {
      if (!c.is_string()) return bad(w + "." + key + " must be an array of class names");
      out->push_back(normalizeClassName(c.get<std::string>()));
    }
  }
  for (auto [key, out] : {std::pair<const char*, float*>{"mean", o.mean}, {"std", o.stddev}}) {
    if (!j.contains(key)) continue;
    if (!j[key].is_array() || j[key].size() != 3) {
      return bad(w + "." + key + " must be 3 numbers (R, G, B, on values in [0, 1])");
    }
    for (int k = 0; k < 3; ++k) {
      if (!j[key][k].is_number()) return bad(w + "." + key + " must be 3 numbers");
      out[k] = j[key][k].get<float>();
    }
  }
  if (!j.contains("classes")) return bad(w + ".classes must list the model's class names");
  if (Status s = validate(o); !s.ok()) return bad(w + ": " + s.error().message);
  return {};
}

Status readFile(const std::string& path, ServerConfig& c) {
  std::ifstream in(path);
  if (!in) return makeError(ErrorCode::kIo, "cannot read the configuration file " + path);
  std::stringstream text;
  text << in.rdbuf();
  const nlohmann::json j = nlohmann::json::parse(text.str(), nullptr, false);
  if (j.is_discarded() || !j.is_object()) return bad(path + " is not a JSON object");
  for (auto it = j.begin(); it != j.end(); ++it) {
    // JSON keys use underscores: "data_dir" for --data-dir.
    if (it.key() == "segmenters") {
      if (!it->is_object()) return bad(path + ": \"segmenters\" must map names to models");
      for (auto m = it->begin(); m != it->end(); ++m) {
        const std::string& name = m.key();
        bool ok_name = !name.empty() && name.size() <= 64;
        for (char ch : name)
          ok_name = ok_name && (std::isalnum(static_cast<unsigned char>(ch)) || ch == '-' ||
                                ch == '_' || ch == '.');
        if (!ok_name) {
          return bad(path + ": segmenter names have 1 to 64 letters, digits, '-', '_' or '.'");
        }
        OnnxSegmenterOptions o;
        const auto base = std::filesystem::absolute(path).parent_path();
        if (Status s = readSegmenter(name, *m, base, o); !s.ok()) {
          return bad(path + ": " + s.error().message);
        }
        c.service.segmenters_2d[name] = o;
      }
      continue;
    }
    std::string name = it.key();
    for (char& ch : name) ch = ch == '_' ? '-' : ch;
    const Option* o = findOption(name);
    if (o == nullptr || name == "config") return bad(path + ": unknown key \"" + it.key() + "\"");
    std::string value;
    if (it->is_string()) {
      value = it->get<std::string>();
    } else if (it->is_number_integer() || it->is_boolean()) {
      value = it->dump();
    } else {
      return bad(path + ": \"" + it.key() + "\" must be a string, an integer or a boolean");
    }
    if (Status s = o->set(c, value); !s.ok()) return bad(path + ": " + s.error().message);
  }
  return {};
}

}  // namespace

std::string defaultWebRoot() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return "";
  const std::filesystem::path root = exe.parent_path().parent_path() / "share" / "semmap" / "web";
  return std::filesystem::is_regular_file(root / "index.html", ec) ? root.string() : "";
}

std::string usage() {
  std::string u =
      "usage: semmapd [--config FILE.json] [--OPTION VALUE]...\n"
      "The JSON file holds the same options with underscores (\"data_dir\": \"/var/lib/semmap\");\n"
      "flags override it, wherever they stand. Only the file can hold 2D segmenters:\n"
      "  \"segmenters\": {\"NAME\": {\"model\": \"FILE.onnx\", \"layout\": "
      "\"yolov8-seg\"|\"yolov8\"|"
      "\"semantic\",\n"
      "                 \"classes\": [...], \"input_width\": 640, \"input_height\": 640, ...}}\n"
      "(see the README); sessions name one in \"segmenter_2d\".\n"
      "       semmapd copy-store --from STORE --to STORE\n"
      "copies every session from one store to another (sqlite:PATH, postgresql://...) and\n"
      "verifies the copy; run again, it copies nothing; a differing session is "
      "refused.\n\noptions:\n";
  u += "  --config FILE          JSON configuration file\n";
  for (const Option& o : options()) {
    std::string flag = std::string("  --") + o.name + " VALUE";
    flag.resize(std::max<std::size_t>(flag.size() + 1, 25), ' ');
    u += flag + o.help + "\n";
  }
  return u;
}

Result<ServerConfig> parseConfig(const std::vector<std::string>& args, bool& help) {
  ServerConfig c;
  help = false;
  if (const char* env = std::getenv("SEMMAP_TOKEN")) c.http.token = env;
  // The file first, wherever --config stands, so that flags override it.
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--config") {
      if (i + 1 >= args.size()) return bad("--config needs a file");
      if (Status s = readFile(args[i + 1], c); !s.ok()) return s.error();
    }
  }
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") {
      help = true;
      return c;
    }
    if (a.rfind("--", 0) != 0) return bad("unexpected argument \"" + a + "\"");
    if (i + 1 >= args.size()) return bad(a + " needs a value");
    const std::string name = a.substr(2);
    if (name == "config") {
      ++i;
      continue;
    }
    const Option* o = findOption(name);
    if (o == nullptr) return bad("unknown option " + a);
    if (Status s = o->set(c, args[++i]); !s.ok()) return s.error();
  }
  ClusterOptions& cluster = c.service.cluster;
  if (!cluster.replica_id.empty()) {
    if (cluster.url.empty()) {
      if (c.port == 0) return bad("a replica on --port 0 needs --advertise-url");
      cluster.url = "http://" + c.host + ":" + std::to_string(c.port);
    }
    if (!(cluster.renew_s * 2 <= cluster.lease_s)) {
      return bad(
          "renew-ms must be at most half of lease-ms, so that a lease is renewed before "
          "it runs out");
    }
  }
  return c;
}

}  // namespace semmap::server
