// The contract of the HTTP API: proto/openapi.yaml documents exactly the routes the server
// registers, and what the server really answers (status, media type, headers, JSON body) is what
// the document says for that operation.
#include <algorithm>
#include <array>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "segment_2d_util.h"
#include "semmap/nav/occupancy_grid.h"
#include "server_fixture.h"

#include <yaml-cpp/yaml.h>

using namespace semmap;
using nlohmann::json;

namespace {

// ---------------------------------------------------------------------------------------------
// The document as JSON

// A YAML scalar as JSON. Quoted scalars (tag "!") stay strings; plain ones become booleans,
// nulls and numbers the way YAML 1.2's core schema reads them, so that `minItems: 3` is a number
// and `'200'` a string.
json scalarJson(const YAML::Node& node) {
  const std::string& s = node.Scalar();
  if (node.Tag() == "!") return s;
  if (s == "true" || s == "True" || s == "TRUE") return true;
  if (s == "false" || s == "False" || s == "FALSE") return false;
  if (s.empty() || s == "~" || s == "null" || s == "Null" || s == "NULL") return nullptr;
  const std::size_t digits = s[0] == '-' || s[0] == '+' ? 1 : 0;
  if (digits < s.size() && s.find_first_not_of("0123456789", digits) == std::string::npos &&
      s.size() < 19) {
    return std::stoll(s);
  }
  // Only text that starts like a number: strtod would also read "inf" and "nan".
  if (digits < s.size() &&
      (std::isdigit(static_cast<unsigned char>(s[digits])) || s[digits] == '.')) {
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (end == s.c_str() + s.size()) return v;
  }
  return s;
}

json yamlJson(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Map: {
      json out = json::object();
      for (const auto& kv : node) out[kv.first.as<std::string>()] = yamlJson(kv.second);
      return out;
    }
    case YAML::NodeType::Sequence: {
      json out = json::array();
      for (const auto& item : node) out.push_back(yamlJson(item));
      return out;
    }
    case YAML::NodeType::Scalar:
      return scalarJson(node);
    default:
      return nullptr;
  }
}

// ---------------------------------------------------------------------------------------------
// Schema validation

// The subset of JSON Schema that the document uses, in OpenAPI 3.0's flavour (nullable instead of
// type lists). A keyword it does not know is itself a problem, so that the document cannot rely on
// a rule nobody checks.
class SchemaValidator {
 public:
  explicit SchemaValidator(const json& document) : doc_(document) {}

  // Every way `value` breaks `schema`, one line each, with a path like $.spec.fusion.k.
  std::vector<std::string> problems(const json& schema, const json& value) const {
    std::vector<std::string> out;
    check(schema, value, "$", out, 0);
    return out;
  }

  // The node a local reference ("#/components/schemas/Error") names, or nullptr.
  const json* resolve(const std::string& ref) const {
    if (ref.rfind("#/", 0) != 0) return nullptr;
    const json* node = &doc_;
    for (std::size_t start = 2; start <= ref.size();) {
      const std::size_t end = std::min(ref.find('/', start), ref.size());
      const std::string key = ref.substr(start, end - start);
      if (!node->is_object() || !node->contains(key)) return nullptr;
      node = &node->at(key);
      start = end + 1;
    }
    return node;
  }

  // The keywords of `schema` that problems() would not check or ignore knowingly.
  static std::vector<std::string> unknownKeywords(const json& schema) {
    static const std::set<std::string> known = {
        "$ref",  "type",     "nullable", "enum",    "required", "properties",
        "items", "minItems", "maxItems", "minimum", "maximum",  "additionalProperties",
        "allOf", "anyOf",    "oneOf",    "default", "example",  "description",
        "title", "format"};
    std::vector<std::string> out;
    for (auto it = schema.begin(); it != schema.end(); ++it) {
      if (known.count(it.key()) == 0) out.push_back(it.key());
    }
    return out;
  }

 private:
  static bool hasType(const json& v, const std::string& type) {
    if (type == "object") return v.is_object();
    if (type == "array") return v.is_array();
    if (type == "string") return v.is_string();
    if (type == "number") return v.is_number();
    if (type == "integer") return v.is_number_integer();
    if (type == "boolean") return v.is_boolean();
    return false;
  }

  void check(const json& schema, const json& value, const std::string& at,
             std::vector<std::string>& out, int depth) const {
    if (depth > 64) return out.push_back(at + ": schemas nest deeper than 64 levels");
    if (!schema.is_object()) return out.push_back(at + ": the schema is not an object");
    for (const std::string& k : unknownKeywords(schema)) {
      out.push_back(at + ": the validator does not support the keyword \"" + k + "\"");
    }
    if (schema.contains("$ref")) {
      const json* target = resolve(schema["$ref"].get<std::string>());
      if (target == nullptr) return out.push_back(at + ": unresolved " + schema["$ref"].dump());
      return check(*target, value, at, out, depth + 1);
    }
    if (value.is_null() && schema.value("nullable", false)) return;
    if (schema.contains("type") && !hasType(value, schema["type"].get<std::string>())) {
      return out.push_back(at + ": expected " + schema["type"].get<std::string>() + ", got " +
                           value.dump().substr(0, 80));
    }
    if (schema.contains("enum")) {
      const json& e = schema["enum"];
      if (std::find(e.begin(), e.end(), value) == e.end()) {
        out.push_back(at + ": " + value.dump() + " is not one of " + e.dump());
      }
    }
    if (value.is_number()) {
      const double v = value.get<double>();
      if (schema.contains("minimum") && v < schema["minimum"].get<double>()) {
        out.push_back(at + ": " + value.dump() + " is below the minimum");
      }
      if (schema.contains("maximum") && v > schema["maximum"].get<double>()) {
        out.push_back(at + ": " + value.dump() + " is above the maximum");
      }
    }
    if (value.is_object()) checkObject(schema, value, at, out, depth);
    if (value.is_array()) {
      if (schema.contains("minItems") && value.size() < schema["minItems"].get<std::size_t>()) {
        out.push_back(at + ": fewer than " + schema["minItems"].dump() + " items");
      }
      if (schema.contains("maxItems") && value.size() > schema["maxItems"].get<std::size_t>()) {
        out.push_back(at + ": more than " + schema["maxItems"].dump() + " items");
      }
      if (schema.contains("items")) {
        for (std::size_t i = 0; i < value.size(); ++i) {
          check(schema["items"], value[i], at + "[" + std::to_string(i) + "]", out, depth + 1);
        }
      }
    }
    for (const json& sub : schema.value("allOf", json::array())) {
      check(sub, value, at, out, depth + 1);
    }
    for (const char* key : {"anyOf", "oneOf"}) {
      if (!schema.contains(key)) continue;
      int matched = 0;
      for (const json& sub : schema[key]) {
        std::vector<std::string> trial;
        check(sub, value, at, trial, depth + 1);
        matched += trial.empty() ? 1 : 0;
      }
      const bool one = std::string(key) == "oneOf";
      if (one ? matched != 1 : matched == 0) {
        out.push_back(at + ": matches " + std::to_string(matched) + " of the " +
                      std::to_string(schema[key].size()) + " schemas of " + key);
      }
    }
  }

  void checkObject(const json& schema, const json& value, const std::string& at,
                   std::vector<std::string>& out, int depth) const {
    for (const json& name : schema.value("required", json::array())) {
      if (!value.contains(name.get<std::string>())) {
        out.push_back(at + ": the required field " + name.dump() + " is missing");
      }
    }
    const json properties = schema.value("properties", json::object());
    for (auto it = value.begin(); it != value.end(); ++it) {
      const std::string child = at + "." + it.key();
      if (properties.contains(it.key())) {
        check(properties[it.key()], it.value(), child, out, depth + 1);
      } else if (schema.contains("additionalProperties")) {
        const json& extra = schema["additionalProperties"];
        if (extra.is_boolean() && !extra.get<bool>()) {
          out.push_back(child + ": the field is not documented (additionalProperties is false)");
        } else if (extra.is_object()) {
          check(extra, it.value(), child, out, depth + 1);
        }
      }
    }
  }

  const json& doc_;
};

// ---------------------------------------------------------------------------------------------
// The document and what it says of answers

// One answer as the checks see it.
struct Reply {
  int status = -1;  // -1: no answer at all
  std::string content_type;
  std::string body;
  httplib::Headers headers;
};

Reply replyOf(const httplib::Result& r) {
  Reply out;
  if (!r) return out;
  out.status = r->status;
  out.content_type = r->get_header_value("Content-Type");
  out.body = r->body;
  out.headers = r->headers;
  return out;
}

std::string lower(std::string s) {
  for (char& ch : s) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return s;
}

std::string upper(std::string s) {
  for (char& ch : s) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
  return s;
}

// "text/plain; version=0.0.4" -> "text/plain".
std::string mediaType(const std::string& content_type) {
  std::string t = content_type.substr(0, content_type.find(';'));
  while (!t.empty() && t.back() == ' ') t.pop_back();
  return lower(t);
}

// The names of a path template's parameters: "/a/{id}/b/{n}" -> {id, n}.
std::vector<std::string> templateParameters(const std::string& path) {
  std::vector<std::string> names;
  for (std::size_t open = path.find('{'); open != std::string::npos;
       open = path.find('{', open + 1)) {
    names.push_back(path.substr(open + 1, path.find('}', open) - open - 1));
  }
  return names;
}

std::string fill(std::string path, const std::map<std::string, std::string>& values) {
  for (const auto& [name, value] : values) {
    const std::string slot = "{" + name + "}";
    for (std::size_t at = path.find(slot); at != std::string::npos; at = path.find(slot)) {
      path.replace(at, slot.size(), value);
    }
  }
  return path;
}

bool isRouterNotFound(const Reply& r) {
  if (r.status != 404) return false;
  const json j = json::parse(r.body, nullptr, false);
  return j.is_object() && j.contains("error") && j["error"].is_object() &&
         j["error"].value("message", "").rfind("no route", 0) == 0;
}

const char* const kMethods[] = {"get",   "put",  "post",    "delete",
                                "patch", "head", "options", "trace"};

class Contract {
 public:
  static const Contract& get() {
    static const Contract contract;
    return contract;
  }

  const json& doc() const { return doc_; }
  const SchemaValidator& validator() const { return validator_; }
  const std::string& loadError() const { return load_error_; }

  const json& schema(const std::string& name) const {
    return doc_.at("components").at("schemas").at(name);
  }

  // A node, or the node its $ref names.
  const json& deref(const json& node) const {
    if (node.is_object() && node.contains("$ref")) {
      const json* target = validator_.resolve(node["$ref"].get<std::string>());
      if (target != nullptr) return *target;
    }
    return node;
  }

  const json* operation(const std::string& method, const std::string& path) const {
    if (!doc_.contains("paths") || !doc_["paths"].contains(path)) return nullptr;
    const json& item = doc_["paths"][path];
    const std::string m = lower(method);
    return item.contains(m) ? &item[m] : nullptr;
  }

  // The operation's parameters with those of its path item (which it may override).
  std::vector<json> parameters(const std::string& method, const std::string& path) const {
    std::map<std::pair<std::string, std::string>, json> by_key;
    const json& item = doc_["paths"][path];
    for (const json* list : {&item, operation(method, path)}) {
      if (list == nullptr || !list->contains("parameters")) continue;
      for (const json& p : (*list)["parameters"]) {
        const json& param = deref(p);
        by_key[{param.value("in", ""), param.value("name", "")}] = param;
      }
    }
    std::vector<json> out;
    for (auto& [key, p] : by_key) out.push_back(p);
    return out;
  }

  // Every way the answer departs from the document: an undocumented status, media type or
  // missing documented header, or a JSON body that breaks the schema.
  std::vector<std::string> answerProblems(const std::string& method, const std::string& path,
                                          const Reply& reply) const {
    const std::string what = method + " " + path + " -> " + std::to_string(reply.status);
    if (reply.status < 0) return {what + ": no answer"};
    const json* op = operation(method, path);
    if (op == nullptr) return {what + ": the operation is not documented"};
    const json& responses = op->at("responses");
    const std::string status = std::to_string(reply.status);
    if (!responses.contains(status)) return {what + ": the status is not documented"};
    const json& doc = deref(responses[status]);
    std::vector<std::string> out;
    const json headers = doc.value("headers", json::object());
    for (auto it = headers.begin(); it != headers.end(); ++it) {
      if (reply.headers.count(it.key()) == 0) {
        out.push_back(what + ": the header " + it.key() + " is missing");
      }
    }
    if (!doc.contains("content")) {
      if (!reply.body.empty()) out.push_back(what + ": a body where none is documented");
      return out;
    }
    const std::string media = mediaType(reply.content_type);
    if (!doc["content"].contains(media)) {
      out.push_back(what + ": the media type \"" + media + "\" is not documented");
      return out;
    }
    const json& content = doc["content"][media];
    if (media != "application/json" || !content.contains("schema")) return out;
    const json body = json::parse(reply.body, nullptr, false);
    if (body.is_discarded()) {
      out.push_back(what + ": the body is not JSON: " + reply.body.substr(0, 200));
      return out;
    }
    for (const std::string& p : validator_.problems(content["schema"], body)) {
      out.push_back(what + ": " + p);
    }
    return out;
  }

  // The documented schema of a request body (media type), or of one part of a multipart body.
  const json& requestSchema(const std::string& method, const std::string& path,
                            const std::string& media, const std::string& part = "") const {
    const json& s =
        deref(operation(method, path)->at("requestBody")).at("content").at(media).at("schema");
    return part.empty() ? s : deref(s).at("properties").at(part);
  }

 private:
  Contract() : validator_(doc_) {
    try {
      doc_ = yamlJson(YAML::LoadFile(SEMMAP_SOURCE_DIR "/proto/openapi.yaml"));
    } catch (const YAML::Exception& e) {
      load_error_ = e.what();
    }
  }

  json doc_;
  SchemaValidator validator_;
  std::string load_error_;
};

std::string joined(const std::vector<std::string>& lines) {
  std::string out;
  for (const std::string& l : lines) out += "  " + l + "\n";
  return out;
}

// Whether the answer is what the document says for the operation; the problems otherwise.
::testing::AssertionResult conforms(const std::string& method, const std::string& path,
                                    const Reply& reply) {
  const auto problems = Contract::get().answerProblems(method, path, reply);
  if (problems.empty()) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << joined(problems) << "body: " << reply.body.substr(0, 400);
}

// Schemas reachable from a node of the document: components/schemas and every schema of a
// parameter, header and media type, with their subschemas.
void collectSchemas(const json& node, const std::string& at,
                    std::vector<std::pair<std::string, const json*>>& out) {
  if (node.is_array()) {
    for (std::size_t i = 0; i < node.size(); ++i) {
      collectSchemas(node[i], at + "/" + std::to_string(i), out);
    }
    return;
  }
  if (!node.is_object()) return;
  for (auto it = node.begin(); it != node.end(); ++it) {
    const std::string child = at + "/" + it.key();
    if (it.key() == "schema") {
      out.emplace_back(child, &it.value());
    } else if (it.key() == "schemas" && at == "/components") {
      for (auto s = it.value().begin(); s != it.value().end(); ++s) {
        out.emplace_back(child + "/" + s.key(), &s.value());
      }
      continue;
    }
    collectSchemas(it.value(), child, out);
  }
}

// The subschemas of a schema, to walk it whole.
std::vector<const json*> subschemas(const json& s) {
  std::vector<const json*> out;
  if (!s.is_object()) return out;
  if (s.contains("properties")) {
    for (auto it = s["properties"].begin(); it != s["properties"].end(); ++it) {
      out.push_back(&it.value());
    }
  }
  if (s.contains("items")) out.push_back(&s["items"]);
  if (s.contains("additionalProperties") && s["additionalProperties"].is_object()) {
    out.push_back(&s["additionalProperties"]);
  }
  for (const char* key : {"allOf", "anyOf", "oneOf"}) {
    if (s.contains(key)) {
      for (const json& sub : s[key]) out.push_back(&sub);
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// A session with frames, and requests for every route

// A free occupancy grid of 20 m x 20 m around the origin: every object is reachable on it.
std::pair<std::string, std::string> freeGrid() {
  OccupancyGrid g;
  g.width = 400;
  g.height = 400;
  g.resolution_m = 0.05;
  g.origin = Eigen::Vector3d(-10.0, -10.0, 0.0);
  g.cells.assign(static_cast<std::size_t>(g.width) * static_cast<std::size_t>(g.height),
                 CellState::kFree);
  return {mapServerYaml(g, "grid.pgm"), encodePgm(g)};
}

// GET of an event stream: the status and headers, then the stream is dropped; error answers are
// read whole.
Reply openStream(httplib::Client& c, const std::string& path) {
  Reply out;
  c.Get(
      path, httplib::Headers{},
      [&](const httplib::Response& res) {
        out.status = res.status;
        out.headers = res.headers;
        out.content_type = res.get_header_value("Content-Type");
        return res.status != 200;
      },
      [&](const char* data, std::size_t n) {
        out.body.append(data, n);
        return true;
      });
  return out;
}

// One page of format=voxels as proto/openapi.yaml describes it, read independently of the
// server's writer.
struct VoxelPage {
  json header;
  std::vector<std::pair<std::array<long, 3>, std::size_t>> cells;  // key, class index
  std::string problem;                                             // empty when well formed
};

VoxelPage readVoxelPage(const std::string& bytes) {
  VoxelPage page;
  auto u32 = [&](std::size_t at) {
    std::uint32_t v = 0;
    for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(bytes[at + i]);
    return v;
  };
  if (bytes.size() < 12 || bytes.compare(0, 4, "SMVX") != 0 || u32(4) != 1) {
    page.problem = "no SMVX version 1 prelude";
    return page;
  }
  const std::size_t n = u32(8);
  const std::size_t start = 12 + n;
  if (start > bytes.size() || start % 4 != 0 || (bytes.size() - start) % 16 != 0) {
    page.problem = "the records do not start on a 4-byte boundary or are truncated";
    return page;
  }
  page.header = json::parse(bytes.substr(12, n), nullptr, false);
  if (!page.header.is_object()) {
    page.problem = "the header is not a JSON object";
    return page;
  }
  for (std::size_t at = start; at < bytes.size(); at += 16) {
    std::array<long, 3> k{};
    for (int i = 0; i < 3; ++i) k[i] = static_cast<std::int32_t>(u32(at + 4 * i));
    const std::size_t class_index = u32(at + 12) & 0xFFFF;
    const double p = (u32(at + 12) >> 16) / 65535.0;
    if (class_index >= page.header["classes"].size() || p <= 0.0) {
      page.problem = "a cell with an unknown class or no probability";
      return page;
    }
    page.cells.push_back({k, class_index});
  }
  if (page.header.value("cells", std::size_t{0}) != page.cells.size()) {
    page.problem = "the header's cells differ from the records";
  }
  return page;
}

// Words for a query parameter: spaces as %20.
std::string urlWords(const std::string& words) {
  std::string out;
  for (char ch : words) out += ch == ' ' ? std::string("%20") : std::string(1, ch);
  return out;
}

class ContractSession : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(Contract::get().loadError().empty()) << Contract::get().loadError();
    frames_ = test::syntheticFrames();
    ASSERT_GE(frames_.size(), 10u);
    auto c = server_.client();
    // Raw frames kept, so that the session can be replayed.
    auto r = c.Post("/v1/sessions", R"({"name": "contract", "keep_raw_frames": true})",
                    "application/json");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201) << r->body;
    id_ = json::parse(r->body)["id"];
    while (next_frame_ < 6) {
      r = postFrame(c, id_);
      ASSERT_TRUE(r);
      ASSERT_EQ(r->status, 201) << r->body.substr(0, 300);
    }
    ASSERT_FALSE(firstObject(c).is_null()) << "the frames made no object to query";
  }

  // One region that holds the whole scene.
  const json kRegions = {
      {"regions",
       {{{"name", "room"},
         {"polygon", {{-10.0, -10.0}, {10.0, -10.0}, {10.0, 10.0}, {-10.0, 10.0}}},
         {"floor_z_m", -1.0},
         {"ceiling_z_m", 3.0}}}}};

  // The session's first object now: imports regroup objects and give them new ids.
  json firstObject(httplib::Client& c) const {
    auto r = c.Get("/v1/sessions/" + id_ + "/objects");
    if (!r || r->status != 200) return nullptr;
    const json list = json::parse(r->body, nullptr, false);
    return list.contains("objects") && !list["objects"].empty() ? list["objects"][0] : json();
  }

  httplib::Result postFrame(httplib::Client& c, const std::string& session) {
    const auto& m = frames_.at(next_frame_++);
    const auto problems = Contract::get().validator().problems(
        Contract::get().requestSchema("POST", "/v1/sessions/{id}/frames", "multipart/form-data",
                                      "meta"),
        json::parse(m.meta));
    EXPECT_TRUE(problems.empty()) << "the posted meta breaks FrameMeta:\n" << joined(problems);
    return c.Post(("/v1/sessions/" + session + "/frames").c_str(), test::frameForm(m));
  }

  // The next recorded frame to localize, with its true pose (the meta's map -> base_footprint
  // edge, which the server does not use) as a tight prior checked against the document; with
  // `bad_prior`, a covariance that is not positive definite.
  httplib::Result localizeFrame(httplib::Client& c, const std::string& session,
                                bool bad_prior = false) {
    const auto& m = frames_.at(next_frame_);
    const json meta = json::parse(m.meta);
    json covariance = json::array();
    for (int i = 0; i < 36; ++i)
      covariance.push_back(i % 7 == 0 ? (bad_prior ? -0.01 : 0.01) : 0.0);
    json prior = {{"covariance", covariance}};
    for (const json& e : meta["transforms"]) {
      if (e["parent"] == "map") {
        prior["pose"] = {{"translation", e["translation"]}, {"rotation", e["rotation"]}};
      }
    }
    const auto problems =
        Contract::get().validator().problems(Contract::get().schema("LocalizePrior"), prior);
    EXPECT_TRUE(problems.empty()) << "the prior breaks LocalizePrior:\n" << joined(problems);
    auto items = test::frameForm(m);
    items.push_back({"prior", prior.dump(), "prior.json", "application/json"});
    return c.Post(("/v1/sessions/" + session + "/localize").c_str(), items);
  }

  // The next recorded frame posted with "pose": "localize": its pose edges left out, its true
  // pose as a tight localize_prior, the meta checked against the document. `refused`: without
  // its instances, which is too few objects (422), and the frame stays next.
  httplib::Result postLocalizedFrame(httplib::Client& c, bool refused) {
    const auto& m = frames_.at(refused ? next_frame_ : next_frame_++);
    json meta = json::parse(m.meta);
    json covariance = json::array();
    for (int i = 0; i < 36; ++i) covariance.push_back(i % 7 == 0 ? 0.01 : 0.0);
    json kept = json::array();
    for (const json& e : meta["transforms"]) {
      if (e["parent"] == "map") {
        meta["localize_prior"] = {
            {"pose", {{"translation", e["translation"]}, {"rotation", e["rotation"]}}},
            {"covariance", covariance}};
      } else {
        kept.push_back(e);
      }
    }
    meta["transforms"] = kept;
    meta["pose"] = "localize";
    auto items = test::frameForm(m);
    if (refused) {
      meta["instances"] = json::array();
      items = test::withPart(items, "masks", nullptr);
    }
    const auto problems = Contract::get().validator().problems(
        Contract::get().requestSchema("POST", "/v1/sessions/{id}/frames", "multipart/form-data",
                                      "meta"),
        meta);
    EXPECT_TRUE(problems.empty()) << "the posted meta breaks FrameMeta:\n" << joined(problems);
    const std::string text = meta.dump();
    items = test::withPart(items, "meta", &text);
    return c.Post(("/v1/sessions/" + id_ + "/frames").c_str(), items);
  }

  // A JSON request whose body is first checked against the documented request schema.
  httplib::Result sendJson(httplib::Client& c, const std::string& method, const std::string& path,
                           const std::string& filled, const json& body) {
    const auto problems = Contract::get().validator().problems(
        Contract::get().requestSchema(method, path, "application/json"), body);
    EXPECT_TRUE(problems.empty()) << method << " " << path << ": the request breaks its schema:\n"
                                  << joined(problems);
    return method == "POST" ? c.Post(filled.c_str(), body.dump(), "application/json")
                            : c.Put(filled.c_str(), body.dump(), "application/json");
  }

  // A /v1/segment request made of a recorded frame, its JSON parts checked against the document.
  httplib::MultipartFormDataItems segmentForm() const {
    const dataset::FrameMessage& m = frames_[0];
    const json meta = json::parse(m.meta);
    const json options = {{"depth_scale", meta["depth_scale"]}, {"method", "expansion"}};
    const Contract& k = Contract::get();
    for (const auto& [part, value] :
         {std::pair<std::string, json>{"intrinsics", meta["intrinsics"]},
          {"instances", meta["instances"]},
          {"options", options}}) {
      const auto problems = k.validator().problems(
          k.requestSchema("POST", "/v1/segment", "multipart/form-data", part), value);
      EXPECT_TRUE(problems.empty()) << "segment part " << part << ":\n" << joined(problems);
    }
    return {{"depth", m.depth, "depth.png", "image/png"},
            {"colour", m.colour, "colour.png", "image/png"},
            {"mask", m.masks, "mask.png", "image/png"},
            {"instances", meta["instances"].dump(), "", "application/json"},
            {"intrinsics", meta["intrinsics"].dump(), "", "application/json"},
            {"options", options.dump(), "", "application/json"}};
  }

  test::InProcessServer server_;
  std::vector<dataset::FrameMessage> frames_;
  std::size_t next_frame_ = 0;
  std::string id_;
};

}  // namespace

// ---------------------------------------------------------------------------------------------
// The document itself

TEST(Contract, DocumentsExactlyTheServersRoutes) {
  const Contract& k = Contract::get();
  ASSERT_TRUE(k.loadError().empty()) << k.loadError();
  ASSERT_EQ(k.doc().value("openapi", ""), "3.0.3");
  std::set<std::pair<std::string, std::string>> documented;
  for (const auto& [path, item] : k.doc().at("paths").items()) {
    for (const char* m : kMethods) {
      if (item.contains(m)) documented.insert({upper(m), path});
    }
  }
  std::set<std::pair<std::string, std::string>> served;
  for (const auto& r : server::routeTable()) {
    EXPECT_TRUE(served.insert(r).second)
        << "the route table lists twice " << r.first << " " << r.second;
  }
  std::string missing, extra;
  for (const auto& r : served) {
    if (documented.count(r) == 0) missing += "  " + r.first + " " + r.second + "\n";
  }
  for (const auto& r : documented) {
    if (served.count(r) == 0) extra += "  " + r.first + " " + r.second + "\n";
  }
  EXPECT_TRUE(missing.empty()) << "served but not documented:\n" << missing;
  EXPECT_TRUE(extra.empty()) << "documented but not served:\n" << extra;

  // Every placeholder of a path is a documented, required path parameter, and no more.
  for (const auto& [method, path] : documented) {
    std::vector<std::string> want = templateParameters(path);
    std::vector<std::string> got;
    for (const json& p : k.parameters(method, path)) {
      if (p.value("in", "") != "path") continue;
      got.push_back(p.value("name", ""));
      EXPECT_TRUE(p.value("required", false)) << method << " " << path << ": " << p.dump();
      EXPECT_TRUE(p.contains("schema")) << method << " " << path << ": " << p.dump();
    }
    std::sort(want.begin(), want.end());
    std::sort(got.begin(), got.end());
    EXPECT_EQ(got, want) << method << " " << path;
    EXPECT_TRUE(k.operation(method, path)->contains("responses")) << method << " " << path;
  }
}

TEST(Contract, EverySchemaUsesOnlyWhatTheValidatorChecks) {
  const Contract& k = Contract::get();
  ASSERT_TRUE(k.loadError().empty()) << k.loadError();
  std::vector<std::pair<std::string, const json*>> todo;
  collectSchemas(k.doc(), "", todo);
  ASSERT_GT(todo.size(), 50u);
  std::size_t walked = 0;
  while (!todo.empty()) {
    const auto [at, schema] = todo.back();
    todo.pop_back();
    ++walked;
    ASSERT_TRUE(schema->is_object()) << at;
    for (const std::string& key : SchemaValidator::unknownKeywords(*schema)) {
      ADD_FAILURE() << at << ": keyword \"" << key << "\" is not checked by the validator";
    }
    if (schema->contains("$ref")) {
      EXPECT_NE(k.validator().resolve((*schema)["$ref"].get<std::string>()), nullptr) << at;
    }
    // A default or an example must itself be valid.
    for (const char* key : {"default", "example"}) {
      if (!schema->contains(key)) continue;
      const auto problems = k.validator().problems(*schema, (*schema)[key]);
      EXPECT_TRUE(problems.empty()) << at << " " << key << ":\n" << joined(problems);
    }
    for (const json* sub : subschemas(*schema)) todo.emplace_back(at + "/*", sub);
  }
  EXPECT_GT(walked, 200u);
}

TEST(Contract, TheValidatorRejectsWrongDocuments) {
  const Contract& k = Contract::get();
  ASSERT_TRUE(k.loadError().empty()) << k.loadError();
  const SchemaValidator& v = k.validator();
  const json& summary = k.schema("SessionSummary");
  const json good = {{"id", "0123456789ab"}, {"name", "kitchen"}, {"created", 1.7e9}, {"frames", 3},
                     {"cells", 120},         {"objects", 2},      {"last_stamp", 0.3}};
  EXPECT_TRUE(v.problems(summary, good).empty()) << joined(v.problems(summary, good));

  json no_id = good;
  no_id.erase("id");
  const auto missing = v.problems(summary, no_id);
  ASSERT_EQ(missing.size(), 1u) << joined(missing);
  EXPECT_NE(missing[0].find("\"id\""), std::string::npos) << missing[0];

  json wrong_type = good;
  wrong_type["frames"] = "3";
  EXPECT_FALSE(v.problems(summary, wrong_type).empty());
  json fraction = good;
  fraction["cells"] = 1.5;  // an integer field
  EXPECT_FALSE(v.problems(summary, fraction).empty());
  json extra = good;
  extra["colour"] = "#ff0000";  // additionalProperties: false
  EXPECT_FALSE(v.problems(summary, extra).empty());
  EXPECT_FALSE(v.problems(summary, json::array()).empty());
  EXPECT_FALSE(v.problems(k.schema("SessionList"), {{"sessions", json::array({no_id})}}).empty());

  // $ref, nullable, enum, minItems and maxItems.
  const json transform = {{"translation", {0, 0, 0}}, {"rotation", {0, 0, 0, 1}}};
  EXPECT_TRUE(v.problems(k.schema("Transform"), transform).empty());
  EXPECT_FALSE(
      v.problems(k.schema("Transform"), {{"translation", {0, 0}}, {"rotation", {0, 0, 0, 1}}})
          .empty());
  EXPECT_FALSE(
      v.problems(k.schema("Transform"), {{"translation", {0, 0, 0}}, {"rotation", {0, 0, 0, 1, 0}}})
          .empty());
  EXPECT_FALSE(v.problems(k.schema("Transform"), nullptr).empty());
  const json robot_pose = k.schema("SessionDetails")["properties"]["robot_pose"];
  EXPECT_TRUE(v.problems(robot_pose, nullptr).empty());
  EXPECT_TRUE(v.problems(robot_pose, transform).empty());
  EXPECT_FALSE(v.problems(robot_pose, {{"translation", {0, 0, 0}}}).empty());
  EXPECT_FALSE(v.problems(k.schema("Health"), {{"status", "ill"}}).empty());
  EXPECT_FALSE(v.problems(json{{"$ref", "#/components/schemas/Nothing"}}, 1).empty());

  // oneOf: a detection is either dropped or placed, never both nor neither.
  const json placed = {{"centroid", {0, 0, 1}}, {"box", {{"min", {0, 0, 0}}, {"max", {1, 1, 1}}}}};
  json detection = {{"instance", 1}, {"class", "cup"},   {"score", 0.9}, {"points", 10},
                    {"voxels", 2},   {"sensor", placed}, {"map", placed}};
  const json& schema = k.schema("FrameDetection");
  EXPECT_TRUE(v.problems(schema, detection).empty()) << joined(v.problems(schema, detection));
  detection["dropped"] = "no depth";
  EXPECT_FALSE(v.problems(schema, detection).empty());
  detection.erase("sensor");
  detection.erase("map");
  EXPECT_TRUE(v.problems(schema, detection).empty());
  detection.erase("dropped");
  EXPECT_FALSE(v.problems(schema, detection).empty());

  // allOf: the full session spec requires what the request schema leaves optional.
  EXPECT_TRUE(v.problems(k.schema("SessionSpecRequest"), {{"name", "x"}}).empty());
  EXPECT_FALSE(v.problems(k.schema("SessionSpec"), {{"name", "x"}}).empty());
  // A keyword the validator does not know is a problem, not a silent pass.
  EXPECT_FALSE(v.problems(json{{"type", "string"}, {"pattern", "^a"}}, "b").empty());
}

// ---------------------------------------------------------------------------------------------
// Real answers

TEST_F(ContractSession, EveryRouteAnswersAsDocumented) {
  auto c = server_.client();
  const auto grid = freeGrid();
  const std::string s = "/v1/sessions/" + id_;
  std::map<std::string, std::function<Reply()>> requests = {
      {"GET /", [&] { return replyOf(c.Get("/")); }},
      {"GET /healthz", [&] { return replyOf(c.Get("/healthz")); }},
      {"GET /metrics", [&] { return replyOf(c.Get("/metrics")); }},
      {"GET /v1/classes", [&] { return replyOf(c.Get("/v1/classes")); }},
      {"GET /v1/methods", [&] { return replyOf(c.Get("/v1/methods")); }},
      {"POST /v1/segment", [&] { return replyOf(c.Post("/v1/segment", segmentForm())); }},
      {"GET /v1/demo/frames/{frame}/segmentation",
       [&] { return replyOf(c.Get("/v1/demo/frames/3/segmentation?method=expansion")); }},
      {"POST /v1/sessions",
       [&] {
         const json spec = {{"name", "second"},
                            {"voxel_m", 0.05},
                            {"segmentation", {{"method", "erosion"}, {"floor", "ransac"}}},
                            {"fusion", {{"k", 0.8}, {"noise_model", "diagonal"}}},
                            {"frames", {{"sensor", "head_camera"}}},
                            {"classes", {{"bottle", "#00ff00"}}},
                            {"navigation", {{"standoff_m", 0.5}}},
                            {"keep_raw_frames", true}};
         return replyOf(sendJson(c, "POST", "/v1/sessions", "/v1/sessions", spec));
       }},
      {"POST /v1/sessions/{id}/replay",
       [&] {
         const json spec = {{"name", "replayed"}, {"fusion", {{"k", 0.7}}}};
         return replyOf(sendJson(c, "POST", "/v1/sessions/{id}/replay", s + "/replay", spec));
       }},
      {"GET /v1/sessions", [&] { return replyOf(c.Get("/v1/sessions")); }},
      {"GET /v1/sessions/{id}", [&] { return replyOf(c.Get(s)); }},
      {"DELETE /v1/sessions/{id}", [&] { return replyOf(c.Delete(s)); }},
      {"PUT /v1/sessions/{id}/transforms",
       [&] {
         const json body = {{"transforms",
                             {{{"parent", "base_link"},
                               {"child", "lidar_link"},
                               {"translation", {0.1, 0.0, 0.3}},
                               {"rotation", {0.0, 0.0, 0.0, 1.0}}}}}};
         return replyOf(
             sendJson(c, "PUT", "/v1/sessions/{id}/transforms", s + "/transforms", body));
       }},
      {"GET /v1/sessions/{id}/transforms", [&] { return replyOf(c.Get(s + "/transforms")); }},
      {"PUT /v1/sessions/{id}/grid",
       [&] {
         return replyOf(c.Put((s + "/grid").c_str(),
                              httplib::MultipartFormDataItems{
                                  {"yaml", grid.first, "grid.yaml", "application/yaml"},
                                  {"image", grid.second, "grid.pgm", "image/x-portable-graymap"}}));
       }},
      {"GET /v1/sessions/{id}/grid", [&] { return replyOf(c.Get(s + "/grid")); }},
      {"POST /v1/sessions/{id}/frames", [&] { return replyOf(postFrame(c, id_)); }},
      {"POST /v1/sessions/{id}/localize", [&] { return replyOf(localizeFrame(c, id_)); }},
      {"GET /v1/sessions/{id}/frames",
       [&] { return replyOf(c.Get(s + "/frames?after=1&limit=3")); }},
      {"GET /v1/sessions/{id}/frames/{sequence}", [&] { return replyOf(c.Get(s + "/frames/2")); }},
      {"GET /v1/sessions/{id}/trajectory", [&] { return replyOf(c.Get(s + "/trajectory")); }},
      {"GET /v1/sessions/{id}/map", [&] { return replyOf(c.Get(s + "/map?format=json")); }},
      {"PUT /v1/sessions/{id}/map",
       [&] {
         auto ot = c.Get(s + "/map?format=ot");
         EXPECT_TRUE(ot && ot->status == 200);
         return replyOf(c.Put((s + "/map?default_class=unknown").c_str(), ot ? ot->body : "",
                              "application/octet-stream"));
       }},
      {"GET /v1/sessions/{id}/objects",
       [&] { return replyOf(c.Get(s + "/objects?min_confidence=0.1")); }},
      {"GET /v1/sessions/{id}/objects/{object}",
       [&] { return replyOf(c.Get(s + "/objects/" + firstObject(c)["id"].dump())); }},
      {"GET /v1/sessions/{id}/nearest",
       [&] {
         const std::string cls = firstObject(c)["class"];
         return replyOf(c.Get(s + "/nearest?class=" + cls + "&from=0,0,0"));
       }},
      {"GET /v1/sessions/{id}/goal",
       [&] {
         const std::string cls = firstObject(c)["class"];
         return replyOf(c.Get(s + "/goal?class=" + cls + "&from=0,0,0"));
       }},
      {"GET /v1/sessions/{id}/at",
       [&] {
         const json p = firstObject(c)["centroid"];
         return replyOf(
             c.Get(s + "/at?point=" + p[0].dump() + "," + p[1].dump() + "," + p[2].dump()));
       }},
      {"PUT /v1/sessions/{id}/regions",
       [&] {
         return replyOf(sendJson(c, "PUT", "/v1/sessions/{id}/regions", s + "/regions", kRegions));
       }},
      {"GET /v1/sessions/{id}/regions", [&] { return replyOf(c.Get(s + "/regions")); }},
      {"GET /v1/sessions/{id}/query",
       [&] {
         const std::string cls = urlWords(firstObject(c)["class"]);
         return replyOf(
             c.Get(s + "/query?q=the%20nearest%20" + cls + "%20in%20the%20room" + "&from=0,0,0"));
       }},
      {"GET /v1/sessions/{id}/events", [&] { return openStream(c, s + "/events"); }},
  };

  // In the table's order, which puts a grid and an import before the queries that use them;
  // the deletion comes last.
  auto routes = server::routeTable();
  std::stable_partition(routes.begin(), routes.end(),
                        [](const auto& r) { return r.first != "DELETE"; });
  std::size_t answered = 0;
  for (const auto& [method, path] : routes) {
    const std::string key = method + " " + path;
    const auto it = requests.find(key);
    if (it == requests.end()) {
      ADD_FAILURE() << "the test has no request for " << key;
      continue;
    }
    const Reply reply = it->second();
    ASSERT_NE(reply.status, -1) << key << ": no answer";
    EXPECT_FALSE(isRouterNotFound(reply)) << key << " is not routed: " << reply.body;
    EXPECT_GE(reply.status, 200) << key << ": " << reply.body.substr(0, 300);
    EXPECT_LT(reply.status, 300) << key << ": " << reply.body.substr(0, 300);
    EXPECT_TRUE(conforms(method, path, reply));
    ++answered;
  }
  EXPECT_EQ(answered, routes.size());
  EXPECT_EQ(answered, requests.size()) << "requests for routes the server does not have";
}

TEST_F(ContractSession, QueriesAndErrorsMatchTheDocument) {
  auto c = server_.client();
  const std::string s = "/v1/sessions/" + id_;
  const json object = firstObject(c);
  const std::string cls = object["class"];
  const std::string id = object["id"].dump();

  // Filters and formats.
  EXPECT_TRUE(conforms("GET", "/v1/sessions/{id}/map",
                       replyOf(c.Get(s + "/map?format=json&class=" + cls +
                                     "&box=-5,-5,-1,5,5,3&min_probability=0.2"))));
  for (const char* format : {"ot", "bt", "ply"}) {
    const Reply r = replyOf(c.Get(s + "/map?format=" + format));
    EXPECT_EQ(r.status, 200) << format;
    EXPECT_FALSE(r.body.empty()) << format;
    EXPECT_TRUE(conforms("GET", "/v1/sessions/{id}/map", r));
  }
  // The viewer's pages, three cells at a time, hold the JSON export's cells, each once.
  const json exported = json::parse(c.Get(s + "/map?format=json")->body);
  const double voxel_m = exported["voxel_m"];
  std::multiset<std::tuple<long, long, long, std::string>> expected, paged;
  for (const json& v : exported["voxels"]) {
    expected.insert({std::lround(std::floor(v[0].get<double>() / voxel_m)),
                     std::lround(std::floor(v[1].get<double>() / voxel_m)),
                     std::lround(std::floor(v[2].get<double>() / voxel_m)),
                     exported["classes"][v[3].get<std::size_t>()]["name"]});
  }
  ASSERT_GT(expected.size(), 6u);
  std::string cursor;
  int pages = 0;
  for (bool more = true; more && pages < 100000; ++pages) {
    const Reply r = replyOf(
        c.Get(s + "/map?format=voxels&limit=3" + (cursor.empty() ? "" : "&after=" + cursor)));
    ASSERT_EQ(r.status, 200) << r.body.substr(0, 300);
    EXPECT_TRUE(conforms("GET", "/v1/sessions/{id}/map", r));
    const VoxelPage page = readVoxelPage(r.body);
    ASSERT_TRUE(page.problem.empty()) << page.problem;
    EXPECT_EQ(page.header["total"], expected.size());
    EXPECT_EQ(page.header["voxel_m"], voxel_m);
    EXPECT_EQ(r.headers.find("X-Semmap-Cells")->second, std::to_string(page.cells.size()));
    EXPECT_LE(page.cells.size(), 3u);
    for (const auto& [k, class_index] : page.cells) {
      paged.insert({k[0], k[1], k[2], page.header["classes"][class_index]["name"]});
    }
    more = !page.header["next"].is_null();
    if (more) cursor = page.header["next"];
  }
  EXPECT_EQ(pages, static_cast<int>((expected.size() + 2) / 3));
  EXPECT_EQ(paged, expected);
  const VoxelPage one = readVoxelPage(c.Get(s + "/map?format=voxels&class=" + cls)->body);
  ASSERT_TRUE(one.problem.empty()) << one.problem;
  EXPECT_TRUE(one.header["next"].is_null());
  for (const auto& [k, class_index] : one.cells) {
    EXPECT_EQ(one.header["classes"][class_index]["name"], cls);
  }

  EXPECT_TRUE(conforms("GET", "/v1/sessions/{id}/objects",
                       replyOf(c.Get(s + "/objects?class=" + cls + "&box=-5,-5,-1,5,5,3"))));
  EXPECT_TRUE(conforms("GET", "/v1/sessions/{id}/goal",
                       replyOf(c.Get(s + "/goal?object=" + id + "&from=0,0,0"))));
  // Goals in words: an object's goal and a region's, and the regions in the details.
  EXPECT_TRUE(
      conforms("PUT", "/v1/sessions/{id}/regions",
               replyOf(sendJson(c, "PUT", "/v1/sessions/{id}/regions", s + "/regions", kRegions))));
  const Reply object_goal =
      replyOf(c.Get(s + "/goal?q=go%20to%20the%20" + urlWords(cls) + "&from=0,0,0"));
  EXPECT_EQ(object_goal.status, 200) << object_goal.body;
  EXPECT_TRUE(conforms("GET", "/v1/sessions/{id}/goal", object_goal));
  const Reply region_goal = replyOf(c.Get(s + "/goal?q=go%20to%20the%20room&from=0,0,0"));
  EXPECT_EQ(region_goal.status, 200) << region_goal.body;
  EXPECT_TRUE(conforms("GET", "/v1/sessions/{id}/goal", region_goal));
  EXPECT_TRUE(json::parse(region_goal.body)["object"].is_null()) << region_goal.body;
  EXPECT_TRUE(conforms("GET", "/v1/sessions/{id}", replyOf(c.Get(s))));
  EXPECT_TRUE(conforms("GET", "/v1/sessions/{id}/query",
                       replyOf(c.Get(s + "/query?q=how%20many%20toothbrushes"))));
  const Reply nowhere = replyOf(c.Get(s + "/at?point=50,50,50"));
  EXPECT_EQ(nowhere.status, 200);
  EXPECT_TRUE(json::parse(nowhere.body)["object"].is_null()) << nowhere.body;
  EXPECT_TRUE(conforms("GET", "/v1/sessions/{id}/at", nowhere));
  // Without from, the robot's latest pose is the start.
  EXPECT_TRUE(
      conforms("GET", "/v1/sessions/{id}/nearest", replyOf(c.Get(s + "/nearest?class=" + cls))));

  // With a grid, nearest ranks by path length and says so.
  const auto grid = freeGrid();
  const Reply put = replyOf(c.Put((s + "/grid").c_str(),
                                  httplib::MultipartFormDataItems{{"yaml", grid.first, "", ""},
                                                                  {"image", grid.second, "", ""}}));
  EXPECT_EQ(put.status, 200) << put.body;
  EXPECT_TRUE(conforms("PUT", "/v1/sessions/{id}/grid", put));
  const Reply path = replyOf(c.Get(s + "/nearest?class=" + cls + "&from=0,0,0"));
  EXPECT_EQ(path.status, 200) << path.body;
  EXPECT_TRUE(conforms("GET", "/v1/sessions/{id}/nearest", path));
  EXPECT_TRUE(json::parse(path.body).contains("path_length_m")) << path.body;
  EXPECT_TRUE(conforms("GET", "/v1/sessions/{id}/goal",
                       replyOf(c.Get(s + "/goal?class=" + cls + "&from=0,0,0"))));
  const Reply image = replyOf(c.Get(s + "/grid?part=image"));
  EXPECT_EQ(image.body.rfind("P5", 0), 0u);
  EXPECT_TRUE(conforms("GET", "/v1/sessions/{id}/grid", image));

  // Errors, each with the status the document gives and the Error schema.
  const std::vector<std::tuple<std::string, std::string, int, std::function<httplib::Result()>>>
      errors = {
          {"GET", "/v1/sessions/{id}", 404, [&] { return c.Get("/v1/sessions/ffffffffffff"); }},
          {"DELETE", "/v1/sessions/{id}", 404,
           [&] { return c.Delete("/v1/sessions/ffffffffffff"); }},
          {"POST", "/v1/sessions", 400,
           [&] { return c.Post("/v1/sessions", "{\"name\":", "application/json"); }},
          {"POST", "/v1/sessions", 400,
           [&] {
             return c.Post("/v1/sessions", R"({"name": "x", "voxel": 1})", "application/json");
           }},
          {"POST", "/v1/sessions", 409,
           [&] { return c.Post("/v1/sessions", R"({"name": "contract"})", "application/json"); }},
          {"POST", "/v1/sessions", 415,
           [&] { return c.Post("/v1/sessions", R"({"name": "y"})", "text/plain"); }},
          {"POST", "/v1/sessions/{id}/replay", 404,
           [&] {
             return c.Post("/v1/sessions/ffffffffffff/replay", R"({"name": "z"})",
                           "application/json");
           }},
          {"POST", "/v1/sessions/{id}/replay", 409,
           [&] {
             // A session made without raw frames has nothing to replay.
             auto made = c.Post("/v1/sessions", R"({"name": "plain"})", "application/json");
             const std::string plain = made ? json::parse(made->body).value("id", "") : "";
             return c.Post(("/v1/sessions/" + plain + "/replay").c_str(), R"({"name": "z"})",
                           "application/json");
           }},
          {"POST", "/v1/sessions/{id}/replay", 415,
           [&] { return c.Post((s + "/replay").c_str(), R"({"name": "z"})", "text/plain"); }},
          {"PUT", "/v1/sessions/{id}/transforms", 400,
           [&] { return c.Put((s + "/transforms").c_str(), "[]", "application/json"); }},
          {"PUT", "/v1/sessions/{id}/grid", 415,
           [&] { return c.Put((s + "/grid").c_str(), "x", "text/plain"); }},
          {"GET", "/v1/sessions/{id}/grid", 400, [&] { return c.Get(s + "/grid?part=png"); }},
          {"POST", "/v1/sessions/{id}/frames", 415,
           [&] { return c.Post((s + "/frames").c_str(), "{}", "application/json"); }},
          {"POST", "/v1/sessions/{id}/frames", 404,
           [&] { return c.Post("/v1/sessions/ffffffffffff/frames", test::frameForm(frames_[0])); }},
          {"POST", "/v1/sessions/{id}/frames", 422, [&] { return postLocalizedFrame(c, true); }},
          {"POST", "/v1/sessions/{id}/localize", 400, [&] { return localizeFrame(c, id_, true); }},
          {"POST", "/v1/sessions/{id}/localize", 404,
           [&] { return localizeFrame(c, "ffffffffffff"); }},
          {"POST", "/v1/sessions/{id}/localize", 415,
           [&] { return c.Post((s + "/localize").c_str(), "{}", "application/json"); }},
          {"POST", "/v1/sessions/{id}/localize", 422,
           [&] {
             // No detection, no prior: nothing to localize from.
             json meta = json::parse(frames_[next_frame_].meta);
             meta["instances"] = json::array();
             auto items = test::frameForm(frames_[next_frame_]);
             items = test::withPart(items, "masks", nullptr);
             const std::string text = meta.dump();
             items = test::withPart(items, "meta", &text);
             return c.Post((s + "/localize").c_str(), items);
           }},
          {"GET", "/v1/sessions/{id}/frames", 400, [&] { return c.Get(s + "/frames?limit=-1"); }},
          {"GET", "/v1/sessions/{id}/frames/{sequence}", 400,
           [&] { return c.Get(s + "/frames/first"); }},
          {"GET", "/v1/sessions/{id}/frames/{sequence}", 404,
           [&] { return c.Get(s + "/frames/999"); }},
          {"GET", "/v1/sessions/{id}/map", 400, [&] { return c.Get(s + "/map?format=obj"); }},
          {"GET", "/v1/sessions/{id}/map", 400, [&] { return c.Get(s + "/map?box=1,2,3"); }},
          {"GET", "/v1/sessions/{id}/map", 400,
           [&] { return c.Get(s + "/map?format=voxels&after=first"); }},
          {"GET", "/v1/sessions/{id}/map", 400,
           [&] { return c.Get(s + "/map?format=voxels&limit=0"); }},
          {"PUT", "/v1/sessions/{id}/map", 415,
           [&] { return c.Put((s + "/map").c_str(), "x", "text/plain"); }},
          {"PUT", "/v1/sessions/{id}/map", 400,
           [&] { return c.Put((s + "/map").c_str(), "not a tree", "application/octet-stream"); }},
          {"GET", "/v1/sessions/{id}/objects", 400,
           [&] { return c.Get(s + "/objects?min_confidence=2"); }},
          {"GET", "/v1/sessions/{id}/objects/{object}", 404,
           [&] { return c.Get(s + "/objects/4000000000"); }},
          {"GET", "/v1/sessions/{id}/nearest", 400, [&] { return c.Get(s + "/nearest"); }},
          {"GET", "/v1/sessions/{id}/nearest", 404,
           [&] { return c.Get(s + "/nearest?class=unicorn&from=0,0,0"); }},
          {"GET", "/v1/sessions/{id}/goal", 400, [&] { return c.Get(s + "/goal"); }},
          {"GET", "/v1/sessions/{id}/at", 400, [&] { return c.Get(s + "/at"); }},
          {"PUT", "/v1/sessions/{id}/regions", 400,
           [&] {
             return c.Put(
                 (s + "/regions").c_str(),
                 R"({"regions": [{"name": "bow tie", "polygon": [[0,0],[1,1],[1,0],[0,1]]}]})",
                 "application/json");
           }},
          {"PUT", "/v1/sessions/{id}/regions", 404,
           [&] {
             return c.Put("/v1/sessions/ffffffffffff/regions", kRegions.dump(), "application/json");
           }},
          {"PUT", "/v1/sessions/{id}/regions", 415,
           [&] { return c.Put((s + "/regions").c_str(), kRegions.dump(), "text/plain"); }},
          {"GET", "/v1/sessions/{id}/regions", 404,
           [&] { return c.Get("/v1/sessions/ffffffffffff/regions"); }},
          {"GET", "/v1/sessions/{id}/query", 400, [&] { return c.Get(s + "/query"); }},
          {"GET", "/v1/sessions/{id}/query", 400,
           [&] { return c.Get(s + "/query?q=the%20xyzzy"); }},
          {"GET", "/v1/sessions/{id}/query", 404,
           [&] {
             return c.Get(s + "/query?q=the%20" + urlWords(cls) + "%20on%20the%20" + urlWords(cls));
           }},
          {"GET", "/v1/sessions/{id}/query", 404,
           [&] { return c.Get("/v1/sessions/ffffffffffff/query?q=a%20cup"); }},
          {"GET", "/v1/sessions/{id}/goal", 400, [&] { return c.Get(s + "/goal?q=the%20xyzzy"); }},
          {"GET", "/v1/sessions/{id}/goal", 400,
           [&] { return c.Get(s + "/goal?q=a%20cup&class=cup"); }},
          {"GET", "/v1/sessions/{id}/events", 404,
           [&] {
             return c.Get("/v1/sessions/ffffffffffff/events");  // answered at once: no stream
           }},
          {"POST", "/v1/segment", 415,
           [&] { return c.Post("/v1/segment", "{}", "application/json"); }},
          {"POST", "/v1/segment", 400,
           [&] {
             return c.Post("/v1/segment", httplib::MultipartFormDataItems{{"depth", "x", "", ""}});
           }},
          {"GET", "/v1/demo/frames/{frame}/segmentation", 404,
           [&] { return c.Get("/v1/demo/frames/24/segmentation"); }},
          {"GET", "/v1/demo/frames/{frame}/segmentation", 400,
           [&] { return c.Get("/v1/demo/frames/1/segmentation?method=magic"); }},
      };
  for (const auto& [method, route, status, send] : errors) {
    const Reply r = replyOf(send());
    EXPECT_EQ(r.status, status) << method << " " << route << ": " << r.body.substr(0, 300);
    EXPECT_FALSE(isRouterNotFound(r)) << method << " " << route;
    EXPECT_TRUE(conforms(method, route, r));
    const auto problems = Contract::get().validator().problems(Contract::get().schema("Error"),
                                                               json::parse(r.body, nullptr, false));
    EXPECT_TRUE(problems.empty()) << method << " " << route << ":\n" << joined(problems);
  }

  // A path the server does not have: the router's 404, in the Error shape.
  const Reply none = replyOf(c.Get("/v1/nothing"));
  EXPECT_TRUE(isRouterNotFound(none)) << none.body;
  EXPECT_TRUE(Contract::get()
                  .validator()
                  .problems(Contract::get().schema("Error"), json::parse(none.body, nullptr, false))
                  .empty())
      << none.body;
}

TEST_F(ContractSession, EventsMatchTheDocument) {
  const Contract& k = Contract::get();
  const json& media = k.operation("GET", "/v1/sessions/{id}/events")
                          ->at("responses")
                          .at("200")
                          .at("content")
                          .at("text/event-stream");
  ASSERT_TRUE(media.contains("x-events")) << "the stream's event types are not listed";
  const json& documented = media["x-events"];

  struct Event {
    std::string type;
    std::string data;
  };
  std::mutex mutex;
  std::vector<Event> events;
  std::atomic<bool> connected{false};
  int status = 0;
  std::string type;
  const std::string path = "/v1/sessions/" + id_ + "/events";
  std::thread listener([&] {
    auto c = server_.client();
    std::string pending;
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    c.Get(
        path, httplib::Headers{},
        [&](const httplib::Response& res) {
          status = res.status;
          type = res.get_header_value("Content-Type");
          return res.status == 200;
        },
        [&](const char* data, std::size_t n) {
          pending.append(data, n);
          // Events end with a blank line; each line is "field: value" or a ": comment".
          for (std::size_t end = pending.find("\n\n"); end != std::string::npos;
               end = pending.find("\n\n")) {
            const std::string block = pending.substr(0, end + 1);
            pending.erase(0, end + 2);
            Event e;
            for (std::size_t at = 0; at < block.size();) {
              const std::size_t eol = block.find('\n', at);
              const std::string line = block.substr(at, eol - at);
              at = eol + 1;
              if (line.rfind(": connected", 0) == 0) connected = true;
              if (line.rfind("event: ", 0) == 0) e.type = line.substr(7);
              if (line.rfind("data: ", 0) == 0) e.data = line.substr(6);
            }
            if (!e.type.empty()) {
              std::lock_guard lock(mutex);
              events.push_back(e);
            }
          }
          return std::chrono::steady_clock::now() < until;
        });
    connected = true;  // also when the stream failed, so that the test goes on and reports
  });
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!connected && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  // A frame (frame, map, objects), a grid (grid), an import (reset, objects), the deletion
  // (deleted), which ends the stream.
  auto c = server_.client();
  const std::string s = "/v1/sessions/" + id_;
  auto r = postFrame(c, id_);
  EXPECT_TRUE(r && r->status == 201);
  // A localization (localized) and a frame fused at the pose it finds (frame, map, objects,
  // localized), which answers as documented.
  r = localizeFrame(c, id_);
  EXPECT_TRUE(r && r->status == 200) << (r ? r->body.substr(0, 300) : "");
  r = postLocalizedFrame(c, false);
  EXPECT_TRUE(r && r->status == 201) << (r ? r->body.substr(0, 300) : "");
  EXPECT_TRUE(conforms("POST", "/v1/sessions/{id}/frames", replyOf(r)));
  EXPECT_TRUE(r && json::parse(r->body, nullptr, false).contains("localized"));
  const auto grid = freeGrid();
  r = c.Put((s + "/grid").c_str(), httplib::MultipartFormDataItems{{"yaml", grid.first, "", ""},
                                                                   {"image", grid.second, "", ""}});
  EXPECT_TRUE(r && r->status == 200);
  auto ot = c.Get(s + "/map?format=ot");
  ASSERT_TRUE(ot && ot->status == 200);
  r = c.Put((s + "/map").c_str(), ot->body, "application/octet-stream");
  EXPECT_TRUE(r && r->status == 200) << (r ? r->body : "");
  r = c.Delete(s);
  EXPECT_TRUE(r && r->status == 204);
  listener.join();

  EXPECT_EQ(status, 200);
  EXPECT_EQ(mediaType(type), "text/event-stream");
  std::set<std::string> seen;
  std::set<std::string> localized_by;
  for (const Event& e : events) {
    seen.insert(e.type);
    if (e.type == "localized") {
      const json data = json::parse(e.data, nullptr, false);
      localized_by.insert(
          data.value("source", "") +
          (data.value("fused", false) && data.contains("sequence") && data.contains("best")
               ? " fused"
               : ""));
    }
    if (!documented.contains(e.type)) {
      ADD_FAILURE() << "the event type " << e.type << " is not documented";
      continue;
    }
    const json data = json::parse(e.data, nullptr, false);
    const auto problems = k.validator().problems(documented[e.type], data);
    EXPECT_TRUE(problems.empty()) << e.type << " event:\n"
                                  << joined(problems) << e.data.substr(0, 300);
  }
  for (const char* want : {"frame", "map", "objects", "grid", "reset", "deleted", "localized"}) {
    EXPECT_TRUE(seen.count(want)) << "no " << want << " event";
  }
  // One for the localize call, one for the frame fused at the pose it found.
  EXPECT_TRUE(localized_by.count("localize")) << "no localized event of POST .../localize";
  EXPECT_TRUE(localized_by.count("frame fused")) << "no localized event of the fused frame";
  for (auto it = documented.begin(); it != documented.end(); ++it) {
    EXPECT_TRUE(k.operation("GET", "/v1/sessions/{id}/events")
                    ->at("description")
                    .get<std::string>()
                    .find(it.key()) != std::string::npos)
        << it.key() << " is not described";
  }
}

TEST(Contract, TheViewersFilesAreServedWithoutTheToken) {
  const auto root = test::uniqueTempDir("semmap-web-root");
  std::filesystem::create_directories(root / "assets");
  std::ofstream(root / "index.html") << "<!doctype html><title>viewer</title>";
  std::ofstream(root / "assets" / "viewer.js") << "console.log('viewer');";
  server::HttpOptions http;
  http.token = "viewer-token";
  http.web_root = root.string();
  {
    test::InProcessServer server(http);
    auto bare = server.client();
    const Reply index = replyOf(bare.Get("/"));
    EXPECT_EQ(index.status, 200);
    EXPECT_EQ(index.body, "<!doctype html><title>viewer</title>");
    EXPECT_TRUE(conforms("GET", "/", index));
    auto script = bare.Get("/assets/viewer.js");
    ASSERT_TRUE(script);
    EXPECT_EQ(script->status, 200);
    EXPECT_EQ(script->body, "console.log('viewer');");
    EXPECT_EQ(
        mediaType(script->get_header_value("Content-Type")).find("javascript") != std::string::npos,
        true)
        << script->get_header_value("Content-Type");
    // The data still needs the token, and nothing outside the root is served: a path with a dot
    // segment is refused before anything decides on it.
    EXPECT_EQ(replyOf(bare.Get("/v1/sessions")).status, 401);
    EXPECT_EQ(replyOf(bare.Get("/assets/../../etc/passwd")).status, 400);
    EXPECT_EQ(replyOf(bare.Get("/assets/none.js")).status, 404);
  }
  std::filesystem::remove_all(root);
}

TEST(Contract, AuthenticationLimitsAndBusyAnswersMatchTheDocument) {
  ASSERT_TRUE(Contract::get().loadError().empty()) << Contract::get().loadError();
  server::HttpOptions http;
  http.token = "contract-token";
  http.max_body_bytes = 1u << 20;
  server::ServiceOptions service;
  service.queue_frames = 0;  // every frame finds the queue full
  test::InProcessServer server(http, service);
  auto bare = server.client();
  const Reply health = replyOf(bare.Get("/healthz"));
  EXPECT_EQ(health.status, 200);
  EXPECT_TRUE(conforms("GET", "/healthz", health));
  for (const auto& [method, path] : server::routeTable()) {
    // Operations the document opens to everyone (security: []) answer without the token.
    const json* op = Contract::get().operation(method, path);
    ASSERT_NE(op, nullptr) << method << " " << path;
    if (op->contains("security") && op->at("security").empty()) {
      const Reply open = replyOf(bare.Get(path));
      EXPECT_EQ(open.status, 200) << method << " " << path;
      EXPECT_TRUE(conforms(method, path, open));
      continue;
    }
    const std::string filled =
        fill(path, {{"id", "0123456789ab"}, {"frame", "0"}, {"sequence", "1"}, {"object", "1"}});
    Reply r;
    if (method == "GET") r = replyOf(bare.Get(filled));
    if (method == "POST") r = replyOf(bare.Post(filled.c_str(), "{}", "application/json"));
    if (method == "PUT") r = replyOf(bare.Put(filled.c_str(), "{}", "application/json"));
    if (method == "DELETE") r = replyOf(bare.Delete(filled.c_str()));
    EXPECT_EQ(r.status, 401) << method << " " << path;
    EXPECT_TRUE(conforms(method, path, r));
  }

  auto c = server.client();
  c.set_bearer_token_auth("contract-token");
  auto created = c.Post("/v1/sessions", R"({"name": "busy"})", "application/json");
  ASSERT_TRUE(created);
  ASSERT_EQ(created->status, 201) << created->body;
  const std::string id = json::parse(created->body)["id"];
  auto m = dataset::frameMessage(test::syntheticSequence(), 0, {}, 0.1);
  ASSERT_TRUE(m.ok());
  const Reply busy =
      replyOf(c.Post(("/v1/sessions/" + id + "/frames").c_str(), test::frameForm(*m)));
  EXPECT_EQ(busy.status, 503) << busy.body;
  EXPECT_TRUE(conforms("POST", "/v1/sessions/{id}/frames", busy));

  const Reply large =
      replyOf(c.Post("/v1/sessions", std::string(2u << 20, ' '), "application/json"));
  EXPECT_EQ(large.status, 413);
  EXPECT_TRUE(conforms("POST", "/v1/sessions", large));
}

// The server's own 2D segmentation and box-only instances: the session naming a segmenter, a
// frame without instances and one with boxes, their answers and log records, and the 400 for a
// segmenter the server does not have.
TEST(Contract, ServerSegmentationAndBoxOnlyInstancesMatchTheDocument) {
  const Contract& k = Contract::get();
  ASSERT_TRUE(k.loadError().empty()) << k.loadError();
  test::InProcessServer server({}, test::withPaintModel());
  auto c = server.client();
  const json spec = {{"name", "camera"}, {"segmenter_2d", "paint"}};
  EXPECT_TRUE(k.validator()
                  .problems(k.requestSchema("POST", "/v1/sessions", "application/json"), spec)
                  .empty());
  const Reply created = replyOf(c.Post("/v1/sessions", spec.dump(), "application/json"));
  ASSERT_EQ(created.status, 201) << created.body;
  EXPECT_TRUE(conforms("POST", "/v1/sessions", created));
  const std::string id = json::parse(created.body)["id"];
  const std::string frames = "/v1/sessions/" + id + "/frames";

  const auto messages = test::syntheticFrames();
  const dataset::FrameMessage bare = test::paintedFrame(messages[0]);
  // Boxes, one per instance of the second frame, without its masks.
  dataset::FrameMessage boxed = messages[1];
  json meta = json::parse(boxed.meta);
  for (json& i : meta["instances"]) i["box"] = {100.5, 60, 40.25, 80};
  boxed.meta = meta.dump();
  boxed.masks.clear();
  std::uint32_t sequence = 0;
  for (const dataset::FrameMessage* m : std::vector<const dataset::FrameMessage*>{&bare, &boxed}) {
    const auto problems = k.validator().problems(
        k.requestSchema("POST", "/v1/sessions/{id}/frames", "multipart/form-data", "meta"),
        json::parse(m->meta));
    EXPECT_TRUE(problems.empty()) << joined(problems);
    const Reply answer = replyOf(c.Post(frames.c_str(), test::frameForm(*m)));
    ASSERT_EQ(answer.status, 201) << answer.body;
    EXPECT_TRUE(conforms("POST", "/v1/sessions/{id}/frames", answer));
    const json a = json::parse(answer.body);
    EXPECT_EQ(a.contains("segmented_2d"), m == &bare);
    sequence = a["sequence"];
    const Reply record = replyOf(c.Get(frames + "/" + std::to_string(sequence)));
    ASSERT_EQ(record.status, 200);
    EXPECT_TRUE(conforms("GET", "/v1/sessions/{id}/frames/{sequence}", record));
  }
  const Reply unknown = replyOf(c.Post(
      "/v1/sessions", json{{"name", "x"}, {"segmenter_2d", "sam"}}.dump(), "application/json"));
  EXPECT_EQ(unknown.status, 400);
  EXPECT_TRUE(conforms("POST", "/v1/sessions", unknown));
}
