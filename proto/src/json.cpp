#include "semmap/proto/json.h"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <vector>

#include "semmap/core/names.h"

namespace semmap::proto {

namespace {

Error bad(const std::string& message) { return makeError(ErrorCode::kInvalidArgument, message); }

Result<Eigen::Vector3d> readVector3(const json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 3) return bad(where + " must be an array of 3 numbers");
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    if (!j[i].is_number() || !std::isfinite(j[i].get<double>())) {
      return bad(where + " must be an array of 3 finite numbers");
    }
    v[i] = j[i].get<double>();
  }
  return v;
}

Result<std::vector<double>> parseNumbers(const std::string& text, std::size_t count,
                                         const std::string& name) {
  std::vector<double> out;
  std::size_t start = 0;
  while (start <= text.size() && out.size() <= count) {
    const std::size_t end = std::min(text.find(',', start), text.size());
    const std::string item = text.substr(start, end - start);
    char* stop = nullptr;
    const double v = std::strtod(item.c_str(), &stop);
    if (item.empty() || stop != item.c_str() + item.size() || !std::isfinite(v)) break;
    out.push_back(v);
    start = end + 1;
    if (end == text.size()) {
      if (out.size() == count) return out;
      break;
    }
  }
  return bad(name + " must be " + std::to_string(count) + " comma-separated finite numbers");
}

std::string shortest(float v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

}  // namespace

json parseRequestJson(std::string_view text) {
  constexpr int kMaxDepth = 64;
  bool too_deep = false;
  json j = json::parse(
      text,
      [&](int depth, json::parse_event_t, json&) {
        if (depth > kMaxDepth) too_deep = true;
        return !too_deep;
      },
      false);
  return too_deep ? json(json::value_t::discarded) : j;
}

std::string dumpSafe(const json& j) {
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

json number(float v) {
  if (!std::isfinite(v)) return json(static_cast<double>(v));  // dumped as null
  return json(std::strtod(shortest(v).c_str(), nullptr));
}

json toJson(const Eigen::Vector3f& v) {
  return json::array({number(v.x()), number(v.y()), number(v.z())});
}

json toJson(const Aabb& box) { return {{"min", toJson(box.min)}, {"max", toJson(box.max)}}; }

json toJson(const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.rotation());
  const Eigen::Vector3d t = T.translation();
  return {{"translation", {t.x(), t.y(), t.z()}}, {"rotation", {q.x(), q.y(), q.z(), q.w()}}};
}

json toJson(const FrameEdge& e) {
  json j = toJson(e.T_parent_child);
  j["parent"] = e.parent;
  j["child"] = e.child;
  return j;
}

json toJson(const PinholeIntrinsics& K) {
  return {{"width", K.width}, {"height", K.height}, {"fx", K.fx},
          {"fy", K.fy},       {"cx", K.cx},         {"cy", K.cy}};
}

Result<Eigen::Vector3f> parseVector3f(const json& j, const std::string& where) {
  auto v = readVector3(j, where);
  if (!v.ok()) return v.error();
  const Eigen::Vector3f f = v->cast<float>();
  if (!f.allFinite()) return bad(where + " is beyond the range of single-precision numbers");
  return f;
}

Result<Aabb> parseAabb(const json& j, const std::string& where) {
  if (!j.is_object() || !j.contains("min") || !j.contains("max")) {
    return bad(where + " needs \"min\" and \"max\"");
  }
  auto lo = parseVector3f(j["min"], where + ".min");
  if (!lo.ok()) return lo.error();
  auto hi = parseVector3f(j["max"], where + ".max");
  if (!hi.ok()) return hi.error();
  Aabb box;
  box.min = *lo;
  box.max = *hi;
  return box;
}

Result<Eigen::Isometry3d> parseTransform(const json& j, const std::string& where) {
  if (!j.is_object() || !j.contains("translation") || !j.contains("rotation")) {
    return bad(where + " needs \"translation\" [x, y, z] and \"rotation\" [x, y, z, w]");
  }
  auto t = readVector3(j["translation"], where + ".translation");
  if (!t.ok()) return t.error();
  const json& r = j["rotation"];
  if (!r.is_array() || r.size() != 4) return bad(where + ".rotation must be [x, y, z, w]");
  double q[4];
  for (int i = 0; i < 4; ++i) {
    if (!r[i].is_number() || !std::isfinite(r[i].get<double>())) {
      return bad(where + ".rotation must hold 4 finite numbers");
    }
    q[i] = r[i].get<double>();
  }
  const Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);
  if (std::abs(quat.norm() - 1.0) > 1e-3) {
    return bad(where + ".rotation is not a unit quaternion (norm " + std::to_string(quat.norm()) +
               ")");
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = quat.normalized().toRotationMatrix();
  T.translation() = *t;
  return T;
}

Result<FrameEdge> parseEdge(const json& j, const std::string& where) {
  if (!j.is_object()) return bad(where + " must be an object");
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& k = it.key();
    if (k != "parent" && k != "child" && k != "translation" && k != "rotation") {
      return bad(where + ": unknown field \"" + k + "\"");
    }
  }
  FrameEdge e;
  if (!j.contains("parent") || !j["parent"].is_string() || !j.contains("child") ||
      !j["child"].is_string()) {
    return bad(where + " needs \"parent\" and \"child\" frame names");
  }
  e.parent = j["parent"].get<std::string>();
  e.child = j["child"].get<std::string>();
  auto T = parseTransform(j, where);
  if (!T.ok()) return T.error();
  e.T_parent_child = *T;
  return e;
}

Result<PinholeIntrinsics> parseIntrinsics(const json& j, const std::string& where) {
  if (!j.is_object()) return bad(where + " must be a JSON object");
  for (const char* key : {"width", "height"}) {
    if (!j.contains(key) || !j[key].is_number_integer() || j[key].get<long long>() < 1 ||
        j[key].get<long long>() > 65535) {
      return bad(where + "." + key + " must be an integer in [1, 65535]");
    }
  }
  for (const char* key : {"fx", "fy", "cx", "cy"}) {
    if (!j.contains(key) || !j[key].is_number() || !std::isfinite(j[key].get<double>())) {
      return bad(where + "." + key + " must be a finite number");
    }
  }
  PinholeIntrinsics K;
  K.width = j["width"].get<int>();
  K.height = j["height"].get<int>();
  K.fx = j["fx"].get<double>();
  K.fy = j["fy"].get<double>();
  K.cx = j["cx"].get<double>();
  K.cy = j["cy"].get<double>();
  if (Status s = K.validate(); !s.ok()) return bad(where + ": " + s.error().message);
  return K;
}

Result<Eigen::Vector3f> parsePoint(const std::string& text, const std::string& name) {
  auto v = parseNumbers(text, 3, name);
  if (!v.ok()) return v.error();
  const Eigen::Vector3f p(static_cast<float>((*v)[0]), static_cast<float>((*v)[1]),
                          static_cast<float>((*v)[2]));
  if (!p.allFinite()) return bad(name + " is beyond the range of single-precision numbers");
  return p;
}

Result<Aabb> parseBox(const std::string& text, const std::string& name) {
  auto v = parseNumbers(text, 6, name);
  if (!v.ok()) return v.error();
  Aabb box;
  for (int i = 0; i < 3; ++i) {
    box.min[i] = static_cast<float>((*v)[static_cast<std::size_t>(i)]);
    box.max[i] = static_cast<float>((*v)[static_cast<std::size_t>(i) + 3]);
    if (!std::isfinite(box.min[i]) || !std::isfinite(box.max[i])) {
      return bad(name + " is beyond the range of single-precision numbers");
    }
    if (box.min[i] > box.max[i]) return bad(name + ": min must not exceed max");
  }
  return box;
}

std::string pointParam(const Eigen::Vector3f& p) {
  return shortest(p.x()) + "," + shortest(p.y()) + "," + shortest(p.z());
}

std::string boxParam(const Aabb& box) { return pointParam(box.min) + "," + pointParam(box.max); }

Result<std::string> checkClassName(const std::string& name, const std::string& where) {
  return checkName(name, NameKind::kClass, where);
}

}  // namespace semmap::proto
