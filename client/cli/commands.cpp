// The CLI's commands other than replay, and what they share.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>

#include "cli.h"
#include "semmap/recording/recording.h"

namespace semmap::cli {

namespace fs = std::filesystem;
using client::ApiError;
using client::Client;
using nlohmann::json;

int fail(int code, const std::string& message) {
  std::cerr << "semmap: " << message << "\n";
  return code;
}

int fail(const ApiError& e, const std::string& doing) {
  if (e.transport) return fail(kUnreachable, doing + ": " + e.message);
  const int code = e.status == 404 ? kNotFound : kFailed;
  return fail(
      code, doing + ": " + e.message + " (HTTP " + std::to_string(e.status) + ", " + e.code + ")");
}

std::optional<Client> connect(const Context& ctx, int& exit_code) {
  auto c = Client::connect(ctx.options);
  if (!c.ok()) {
    exit_code = fail(kUsage, c.error().message);
    return std::nullopt;
  }
  return std::move(*c);
}

std::optional<std::string> resolveSession(Client& c, const Context& ctx, int& exit_code) {
  if (ctx.session.empty()) {
    exit_code = fail(kUsage, "no session given: use --session ID|NAME or set SEMMAP_SESSION");
    return std::nullopt;
  }
  auto s = c.session(ctx.session);
  if (s.ok()) return s->id;
  if (s.error().status != 404) {
    exit_code = fail(s.error(), "session " + ctx.session);
    return std::nullopt;
  }
  // Not an id: a name?
  auto list = c.listSessions();
  if (!list.ok()) {
    exit_code = fail(list.error(), "listing sessions");
    return std::nullopt;
  }
  std::vector<std::string> ids;
  for (const auto& summary : *list) {
    if (summary.name == ctx.session) ids.push_back(summary.id);
  }
  if (ids.size() == 1) return ids[0];
  exit_code = ids.empty() ? fail(kNotFound, "no session has the id or name \"" + ctx.session + "\"")
                          : fail(kFailed, std::to_string(ids.size()) + " sessions are named \"" +
                                              ctx.session + "\"; give its id");
  return std::nullopt;
}

void printTable(std::ostream& out, const std::vector<std::string>& header,
                const std::vector<std::vector<std::string>>& rows) {
  std::vector<std::size_t> width(header.size());
  for (std::size_t k = 0; k < header.size(); ++k) width[k] = header[k].size();
  for (const auto& row : rows) {
    for (std::size_t k = 0; k < row.size() && k < width.size(); ++k) {
      width[k] = std::max(width[k], row[k].size());
    }
  }
  auto line = [&](const std::vector<std::string>& cells) {
    std::string s;
    for (std::size_t k = 0; k < cells.size(); ++k) {
      s += cells[k];
      if (k + 1 < cells.size()) s += std::string(width[k] - cells[k].size() + 2, ' ');
    }
    out << s << "\n";
  };
  line(header);
  for (const auto& row : rows) line(row);
}

std::string fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::string vec3(const Eigen::Vector3f& v, int decimals) {
  return fixed(v.x(), decimals) + "," + fixed(v.y(), decimals) + "," + fixed(v.z(), decimals);
}

std::optional<double> parseNumber(const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v) || v < 0) {
    return std::nullopt;
  }
  return v;
}

std::optional<Eigen::Vector3f> parsePoint(const std::string& text) {
  Eigen::Vector3f p;
  std::stringstream in(text);
  for (int k = 0; k < 3; ++k) {
    std::string part;
    if (!std::getline(in, part, ',')) return std::nullopt;
    char* end = nullptr;
    const double v = std::strtod(part.c_str(), &end);
    if (part.empty() || end != part.c_str() + part.size() || !std::isfinite(v)) return std::nullopt;
    p[k] = static_cast<float>(v);
  }
  std::string extra;
  if (std::getline(in, extra)) return std::nullopt;
  return p;
}

Target target(const Context& ctx) {
  Target t;
  t.client = connect(ctx, t.exit_code);
  if (!t.client) return t;
  auto id = resolveSession(*t.client, ctx, t.exit_code);
  if (!id) {
    t.client.reset();
    return t;
  }
  t.id = *id;
  return t;
}

void printJson(const json& j) { std::cout << j.dump(2) << "\n"; }

namespace {

std::string stamp(double unix_seconds) {
  const auto t = static_cast<std::time_t>(unix_seconds);
  char buf[32];
  std::tm tm{};
  gmtime_r(&t, &tm);
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%SZ", &tm);
  return buf;
}

void printDetails(const client::SessionDetails& d) {
  std::cout << "session  " << d.id << "\n"
            << "name     " << d.name << "\n"
            << "created  " << stamp(d.created_s) << "\n"
            << "frames   " << d.frames << " (last stamp " << fixed(d.last_stamp_s, 3) << " s)\n"
            << "cells    " << d.cells << "\n"
            << "objects  " << d.objects << "\n"
            << "grid     " << (d.grid ? "yes" : "no") << "\n";
  if (d.robot_pose) {
    const Eigen::Vector3d t = d.robot_pose->translation();
    const double yaw = std::atan2(d.robot_pose->linear()(1, 0), d.robot_pose->linear()(0, 0));
    std::cout << "robot    " << vec3(t.cast<float>()) << " yaw " << fixed(yaw, 3) << " rad\n";
  }
  if (!d.classes.empty()) {
    std::cout << "\n";
    std::vector<std::vector<std::string>> rows;
    for (const auto& c : d.classes) {
      rows.push_back({c.name, c.colour, std::to_string(c.voxels), std::to_string(c.objects)});
    }
    printTable(std::cout, {"CLASS", "COLOUR", "VOXELS", "OBJECTS"}, rows);
  }
}

Result<std::string> readAll(const std::string& path) { return recording::readFile(path); }

int sessionCreate(Context& ctx, Client& c) {
  if (ctx.args.positional.size() != 2) return fail(kUsage, "usage: semmap session create NAME");
  json spec = json::object();
  if (ctx.args.has("spec")) {
    auto text = readAll(ctx.args.get("spec"));
    if (!text.ok()) return fail(kBadInput, text.error().message);
    spec = json::parse(*text, nullptr, false);
    if (!spec.is_object()) return fail(kBadInput, ctx.args.get("spec") + " is not a JSON object");
  }
  spec["name"] = ctx.args.positional[1];
  if (ctx.args.has("voxel")) {
    const auto v = parseNumber(ctx.args.get("voxel"));
    if (!v) return fail(kUsage, "--voxel needs a number of metres");
    spec["voxel_m"] = *v;
  }
  if (ctx.args.has("method")) spec["segmentation"]["method"] = ctx.args.get("method");
  if (ctx.args.has("keep-raw")) spec["keep_raw_frames"] = true;
  proto::SessionSpec parsed;
  if (Status st = proto::fromJson(spec, parsed); !st.ok()) {
    return fail(kUsage, "session specification: " + st.error().message);
  }
  auto d = c.createSession(parsed);
  if (!d.ok()) return fail(d.error(), "creating session " + ctx.args.positional[1]);
  if (ctx.json) {
    printJson(proto::toJson(*d));
  } else {
    std::cout << d->id << "\n";
  }
  return kOk;
}

int sessionList(Context& ctx, Client& c) {
  auto list = c.listSessions();
  if (!list.ok()) return fail(list.error(), "listing sessions");
  if (ctx.json) {
    printJson(proto::toJson(proto::SessionList{*list}));
    return kOk;
  }
  std::vector<std::vector<std::string>> rows;
  for (const auto& s : *list) {
    rows.push_back({s.id, s.name, std::to_string(s.frames), std::to_string(s.cells),
                    std::to_string(s.objects), stamp(s.created_s)});
  }
  printTable(std::cout, {"ID", "NAME", "FRAMES", "CELLS", "OBJECTS", "CREATED"}, rows);
  return kOk;
}

}  // namespace

int sessionCommand(Context& ctx) {
  const auto& p = ctx.args.positional;
  if (p.empty()) return fail(kUsage, "session needs create, list, show or delete");
  const std::string& verb = p[0];
  if (verb != "create" && verb != "list" && verb != "show" && verb != "delete") {
    return fail(kUsage, "unknown session command \"" + verb + "\"");
  }
  if ((verb == "list" && p.size() != 1) || ((verb == "show" || verb == "delete") && p.size() > 2)) {
    return fail(kUsage, "too many arguments to session " + verb);
  }
  int code = kOk;
  auto c = connect(ctx, code);
  if (!c) return code;
  if (verb == "create") return sessionCreate(ctx, *c);
  if (verb == "list") return sessionList(ctx, *c);
  if (p.size() == 2) ctx.session = p[1];
  const auto id = resolveSession(*c, ctx, code);
  if (!id) return code;
  if (verb == "delete") {
    if (auto d = c->deleteSession(*id); !d.ok()) return fail(d.error(), "deleting " + *id);
    if (ctx.json) {
      printJson({{"deleted", *id}});
    } else {
      std::cout << "deleted " << *id << "\n";
    }
    return kOk;
  }
  auto d = c->session(*id);
  if (!d.ok()) return fail(d.error(), "session " + *id);
  if (ctx.json) {
    printJson(proto::toJson(*d));
  } else {
    printDetails(*d);
  }
  return kOk;
}

int objectsCommand(Context& ctx) {
  if (!ctx.args.positional.empty()) return fail(kUsage, "objects takes no arguments");
  client::ObjectQuery q;
  q.class_name = ctx.args.get("class");
  if (ctx.args.has("min-confidence")) {
    q.min_confidence = parseNumber(ctx.args.get("min-confidence"));
    if (!q.min_confidence) return fail(kUsage, "--min-confidence needs a number");
  }
  Target t = target(ctx);
  if (!t.client) return t.exit_code;
  auto list = t.client->objects(t.id, q);
  if (!list.ok()) return fail(list.error(), "objects of " + t.id);
  if (ctx.json) {
    printJson(proto::toJson(*list));
    return kOk;
  }
  std::vector<std::vector<std::string>> rows;
  for (const client::Object& o : list->objects) {
    const Eigen::Vector3f size = o.box.max - o.box.min;
    rows.push_back({std::to_string(o.id), o.class_name, fixed(o.confidence, 2),
                    std::to_string(o.voxels), std::to_string(o.observations), vec3(o.centroid),
                    vec3(size, 2), fixed(o.last_seen_s, 2)});
  }
  printTable(std::cout,
             {"ID", "CLASS", "CONF", "VOXELS", "SEEN", "CENTROID (m)", "SIZE (m)", "LAST SEEN"},
             rows);
  return kOk;
}

int nearestCommand(Context& ctx) {
  if (ctx.args.positional.size() != 1) return fail(kUsage, "usage: semmap nearest CLASS");
  std::optional<Eigen::Vector3f> from;
  if (ctx.args.has("from")) {
    from = parsePoint(ctx.args.get("from"));
    if (!from) return fail(kUsage, "--from needs x,y,z in metres");
  }
  std::optional<double> min_confidence;
  if (ctx.args.has("min-confidence")) {
    min_confidence = parseNumber(ctx.args.get("min-confidence"));
    if (!min_confidence) return fail(kUsage, "--min-confidence needs a number");
  }
  Target t = target(ctx);
  if (!t.client) return t.exit_code;
  const std::string& cls = ctx.args.positional[0];
  auto n = t.client->nearest(t.id, cls, from, min_confidence);
  if (!n.ok()) return fail(n.error(), "nearest " + cls);
  if (ctx.json) {
    printJson(proto::toJson(*n));
    return kOk;
  }
  std::cout << n->object.class_name << " " << n->object.id << " at " << vec3(n->object.centroid)
            << ", " << fixed(n->distance_m, 2) << " m from " << vec3(n->from);
  if (n->path_length_m) std::cout << " (path to beside it " << fixed(*n->path_length_m, 2) << " m)";
  std::cout << "\n";
  return kOk;
}

int exportCommand(Context& ctx) {
  client::MapQuery q;
  q.format = ctx.args.get("format", "ot");
  q.class_name = ctx.args.get("class");
  const std::string out = ctx.args.get("output");
  if (!ctx.args.positional.empty() || out.empty()) {
    return fail(kUsage, "usage: semmap export --format ot|bt|ply|json -o FILE");
  }
  if (ctx.args.has("box")) {
    std::stringstream in(ctx.args.get("box"));
    std::vector<float> v;
    for (std::string part; std::getline(in, part, ',');) {
      const auto p = parsePoint(part + ",0,0");
      if (!p) return fail(kUsage, "--box needs six numbers");
      v.push_back(p->x());
    }
    if (v.size() != 6) return fail(kUsage, "--box needs six numbers");
    q.box = Aabb{{v[0], v[1], v[2]}, {v[3], v[4], v[5]}};
  }
  if (ctx.args.has("min-probability")) {
    q.min_probability = parseNumber(ctx.args.get("min-probability"));
    if (!q.min_probability) return fail(kUsage, "--min-probability needs a number");
  }
  Target t = target(ctx);
  if (!t.client) return t.exit_code;
  auto bytes = t.client->exportMap(t.id, q);
  if (!bytes.ok()) return fail(bytes.error(), "export");
  if (out == "-") {
    std::cout.write(bytes->data(), static_cast<std::streamsize>(bytes->size()));
    return kOk;
  }
  // Written beside the target and renamed, so that an interrupted export leaves no half file.
  const std::string tmp = out + ".part";
  {
    std::ofstream f(tmp, std::ios::binary);
    f.write(bytes->data(), static_cast<std::streamsize>(bytes->size()));
    if (!f) return fail(kBadInput, "cannot write " + out);
  }
  std::error_code ec;
  fs::rename(tmp, out, ec);
  if (ec) return fail(kBadInput, "cannot write " + out + ": " + ec.message());
  if (ctx.json) {
    printJson({{"file", out}, {"bytes", bytes->size()}, {"format", q.format}});
  } else {
    std::cout << "wrote " << bytes->size() << " bytes (" << q.format << ") to " << out << "\n";
  }
  return kOk;
}

int importCommand(Context& ctx) {
  if (ctx.args.positional.size() != 1) return fail(kUsage, "usage: semmap import FILE");
  auto bytes = readAll(ctx.args.positional[0]);
  if (!bytes.ok()) return fail(kBadInput, bytes.error().message);
  Target t = target(ctx);
  if (!t.client) return t.exit_code;
  auto a = t.client->importMap(t.id, *bytes, ctx.args.get("default-class"));
  if (!a.ok()) return fail(a.error(), "import");
  if (ctx.json) {
    printJson(proto::toJson(*a));
  } else {
    std::cout << "imported " << a->cells << " cells, " << a->objects << " objects\n";
  }
  return kOk;
}

int gridCommand(Context& ctx) {
  const auto& p = ctx.args.positional;
  if (p.size() != 2 || p[0] != "set") return fail(kUsage, "usage: semmap grid set FILE.yaml");
  auto yaml = readAll(p[1]);
  if (!yaml.ok()) return fail(kBadInput, yaml.error().message);
  // The map_server YAML names its image; a relative name is relative to the YAML's folder.
  std::string image_name;
  std::istringstream lines(*yaml);
  for (std::string line; std::getline(lines, line);) {
    const auto colon = line.find(':');
    if (colon == std::string::npos) continue;
    std::string key = line.substr(0, colon);
    key.erase(0, key.find_first_not_of(" \t"));
    if (key != "image") continue;
    image_name = line.substr(colon + 1);
    image_name.erase(0, image_name.find_first_not_of(" \t\"'"));
    image_name.erase(image_name.find_last_not_of(" \t\r\"'") + 1);
  }
  if (image_name.empty()) return fail(kBadInput, p[1] + " names no image (\"image: FILE\")");
  fs::path image_path(image_name);
  if (image_path.is_relative()) image_path = fs::path(p[1]).parent_path() / image_path;
  auto image = readAll(image_path.string());
  if (!image.ok()) return fail(kBadInput, image.error().message);
  Target t = target(ctx);
  if (!t.client) return t.exit_code;
  auto g = t.client->putGrid(t.id, *yaml, *image);
  if (!g.ok()) return fail(g.error(), "grid set");
  if (ctx.json) {
    printJson(proto::toJson(*g));
  } else {
    std::cout << "grid " << g->width << " x " << g->height << " cells of "
              << fixed(g->resolution_m, 3) << " m\n";
  }
  return kOk;
}

int healthCommand(Context& ctx) {
  double wait_s = 0.0;
  if (ctx.args.has("wait")) {
    const auto w = parseNumber(ctx.args.get("wait"));
    if (!w) return fail(kUsage, "--wait needs a number of seconds");
    wait_s = *w;
  }
  int code = kOk;
  ctx.options.max_attempts = 1;
  auto c = connect(ctx, code);
  if (!c) return code;
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(wait_s);
  for (;;) {
    auto h = c->health();
    if (h.ok()) {
      if (ctx.json) {
        printJson({{"status", "ok"}, {"server", ctx.options.server}});
      } else {
        std::cout << "ok " << ctx.options.server << "\n";
      }
      return kOk;
    }
    if (!h.error().transport || std::chrono::steady_clock::now() >= until) {
      return fail(h.error(), "health");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
}

}  // namespace semmap::cli
