#include "semmap/proto/localize.h"

#include <cmath>

#include "reading.h"

namespace semmap::proto {

using detail::reading;
using detail::transformAt;

namespace {

std::array<double, 36> covarianceAt(const json& j) {
  if (!j.is_array() || j.size() != 36) {
    throw std::runtime_error("covariance must be 36 numbers (6 x 6, row-major)");
  }
  std::array<double, 36> out{};
  for (std::size_t i = 0; i < 36; ++i) {
    if (!j[i].is_number() || !std::isfinite(j[i].get<double>())) {
      throw std::runtime_error("covariance[" + std::to_string(i) + "] is not a finite number");
    }
    out[i] = j[i].get<double>();
  }
  return out;
}

LocalizeHypothesis hypothesisAt(const json& h) {
  LocalizeHypothesis w;
  w.pose = transformAt(h.at("pose"), "pose");
  w.covariance = covarianceAt(h.at("covariance"));
  w.score = h.at("score").get<double>();
  w.fitness_m = h.at("fitness_m").get<double>();
  w.converged = h.at("converged").get<bool>();
  for (const json& m : h.at("matches")) {
    w.matches.push_back({m.at("instance").get<std::uint32_t>(), m.at("class").get<std::string>(),
                         m.at("object").get<std::uint32_t>(), m.at("residual_m").get<double>()});
  }
  return w;
}

}  // namespace

json toJson(const LocalizeHypothesis& h) {
  json matches = json::array();
  for (const LocalizeMatch& m : h.matches) {
    matches.push_back({{"instance", m.instance},
                       {"class", m.class_name},
                       {"object", m.object},
                       {"residual_m", m.residual_m}});
  }
  return {{"pose", toJson(h.pose)},   {"covariance", h.covariance}, {"score", h.score},
          {"fitness_m", h.fitness_m}, {"converged", h.converged},   {"matches", matches}};
}

Status fromJson(const json& j, LocalizeHypothesis& out) {
  return reading("a hypothesis", [&]() -> Status {
    out = hypothesisAt(j);
    return {};
  });
}

json toJson(const LocalizePrior& p) {
  return {{"pose", toJson(p.pose)}, {"covariance", p.covariance}};
}

Status fromJson(const json& j, LocalizePrior& out) {
  return reading("the prior", [&]() -> Status {
    if (!j.is_object()) throw std::runtime_error("the prior is not a JSON object");
    out.pose = transformAt(j.at("pose"), "prior.pose");
    out.covariance = covarianceAt(j.at("covariance"));
    return {};
  });
}

json toJson(const Localization& l) {
  json hypotheses = json::array();
  for (const LocalizeHypothesis& h : l.hypotheses) hypotheses.push_back(toJson(h));
  return {{"frame_id", "map"},
          {"frame", l.frame},
          {"planar", l.planar},
          {"accepted", l.accepted},
          {"ambiguous", l.ambiguous},
          {"detections", l.detections},
          {"matched", l.matched},
          {"hypotheses", hypotheses},
          {"times_ms", {{"segmentation", l.segmentation_ms}, {"total", l.total_ms}}}};
}

Status fromJson(const json& j, Localization& out) {
  return reading("a localization", [&]() -> Status {
    out.frame = j.at("frame").get<std::string>();
    out.planar = j.at("planar").get<bool>();
    out.accepted = j.at("accepted").get<bool>();
    out.ambiguous = j.at("ambiguous").get<bool>();
    out.detections = j.at("detections").get<std::size_t>();
    out.matched = j.at("matched").get<std::size_t>();
    out.hypotheses.clear();
    for (const json& h : j.at("hypotheses")) {
      if (Status st = fromJson(h, out.hypotheses.emplace_back()); !st.ok()) return st;
    }
    out.segmentation_ms = j.at("times_ms").at("segmentation").get<double>();
    out.total_ms = j.at("times_ms").at("total").get<double>();
    return {};
  });
}

json toJson(const FrameLocalization& l) {
  json j = toJson(l.hypothesis);
  j["frame"] = l.frame;
  return j;
}

Status fromJson(const json& j, FrameLocalization& out) {
  return reading("a frame's localization", [&]() -> Status {
    out.frame = j.at("frame").get<std::string>();
    out.hypothesis = hypothesisAt(j);
    return {};
  });
}

json toJson(const LocalizedEvent& e) {
  json j = {{"source", e.source}, {"stamp", e.stamp_s},     {"frame", e.frame},
            {"planar", e.planar}, {"accepted", e.accepted}, {"ambiguous", e.ambiguous},
            {"fused", e.fused}};
  if (e.sequence) j["sequence"] = *e.sequence;
  if (e.best) j["best"] = toJson(*e.best);
  if (!e.refused.empty()) j["refused"] = e.refused;
  return j;
}

Status fromJson(const json& j, LocalizedEvent& out) {
  return reading("a localized event", [&]() -> Status {
    out = LocalizedEvent{};
    out.source = j.at("source").get<std::string>();
    out.stamp_s = j.at("stamp").get<double>();
    if (j.contains("sequence")) out.sequence = j["sequence"].get<std::uint32_t>();
    out.frame = j.at("frame").get<std::string>();
    out.planar = j.at("planar").get<bool>();
    out.accepted = j.at("accepted").get<bool>();
    out.ambiguous = j.at("ambiguous").get<bool>();
    out.fused = j.at("fused").get<bool>();
    if (j.contains("best")) out.best = hypothesisAt(j["best"]);
    out.refused = j.value("refused", std::string());
    return {};
  });
}

}  // namespace semmap::proto
