// Relocalization in the service: POST .../localize, and the stage of a frame posted with
// "pose": "localize" (fused at the pose found, or refused with nothing changed).

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "frame_job.h"
#include "wire.h"

namespace semmap::server {

using pipeline::Clock;
using pipeline::dropBeliefEdges;
using pipeline::InFlight;
using pipeline::localizedEvent;
using pipeline::msSince;

namespace pipeline {

void dropBeliefEdges(std::vector<FrameEdge>& edges, const FrameNames& names) {
  edges.erase(std::remove_if(edges.begin(), edges.end(),
                             [&](const FrameEdge& e) {
                               return e.parent == names.map || e.parent == names.odom;
                             }),
              edges.end());
}

}  // namespace pipeline

namespace {

std::string fixed(double v, int digits) {
  char text[32];
  std::snprintf(text, sizeof text, "%.*f", digits, v);
  return text;
}

// Why an answer may not be fused at, or empty when it may.
std::string whyNotFused(const LocalizeAnswer& a, const LocalizeOptions& options) {
  if (a.hypotheses.empty()) return "no pose agrees with the detections";
  const LocalizeHypothesis& best = a.hypotheses[0];
  if (!a.accepted) {
    const Covariance6d& c = best.covariance;
    const double sigma_m = std::sqrt(std::max({c(0, 0), c(1, 1), c(2, 2), 0.0}));
    const double sigma_deg = std::sqrt(std::max({c(3, 3), c(4, 4), c(5, 5), 0.0})) * 180.0 / M_PI;
    return "not accepted: the best pose scores " + fixed(best.score, 2) + " (" +
           fixed(options.accept_score, 2) + " needed) with " + std::to_string(best.matches.size()) +
           " matched objects, its ICP " + (best.converged ? "converged" : "did not converge") +
           ", its sigmas " + fixed(sigma_m * 100.0, 1) + " cm and " + fixed(sigma_deg, 2) +
           " deg (at most " + fixed(options.max_sigma_m * 100.0, 1) + " cm and " +
           fixed(options.max_sigma_deg, 2) + " deg)";
  }
  if (a.ambiguous) {
    const double second = a.hypotheses.size() > 1 ? a.hypotheses[1].score : 0.0;
    return "ambiguous: a distinct pose scores " + fixed(second, 2) + " against the best's " +
           fixed(best.score, 2) + " (within " + fixed(options.ambiguity_ratio, 2) + " of it)";
  }
  return {};
}

}  // namespace

namespace pipeline {

proto::LocalizedEvent localizedEvent(const std::string& source, double stamp_s,
                                     const LocalizeAnswer* a, const std::string& refused) {
  proto::LocalizedEvent e;
  e.source = source;
  e.stamp_s = stamp_s;
  e.refused = refused;
  if (a != nullptr) {
    e.frame = a->frame;
    e.planar = a->planar;
    e.accepted = a->accepted;
    e.ambiguous = a->ambiguous;
    const proto::Localization wire = localizationOf(*a);
    if (!wire.hypotheses.empty()) e.best = wire.hypotheses.front();
  }
  return e;
}

}  // namespace pipeline

Status Service::localizeStage(FrameJob& job) {
  Session& session = job.session;
  FrameInput& input = job.decoded.input;
  const FrameNames& names = session.settings.config.frames;
  dropBeliefEdges(input.transforms, names);
  const double stamp = input.stamp;
  auto refuse = [&](const Error& e, const LocalizeAnswer* a) {
    metrics_.add("semmap_localize_total", "result=\"refused\"");
    session.events->publish("localized",
                            proto::toJson(localizedEvent("frame", stamp, a, e.message)));
    return e;
  };
  // The found pose is base_footprint's: the frame needs its mounting, as any frame does.
  {
    std::shared_lock lock(session.map_mutex);
    FrameTree tree = session.mapping->frameTree();
    tree.clearDynamic();
    bool mounted = true;
    for (const FrameEdge& e : input.transforms) {
      mounted = mounted && tree.setDynamic(e.parent, e.child, e.T_parent_child).ok();
    }
    if (!mounted || !tree.lookup(names.base_footprint, names.sensor).ok()) {
      return refuse(makeError(ErrorCode::kInvalidArgument,
                              "a frame with \"pose\": \"localize\" needs its mounting, a path " +
                                  names.base_footprint + " -> " + names.sensor +
                                  " in the session's static transforms or the frame's own"),
                    nullptr);
    }
  }
  std::optional<PosePrior> prior;
  if (job.decoded.localize_prior) prior = priorOf(*job.decoded.localize_prior);
  const auto t0 = Clock::now();
  const LocalizeOptions options;
  std::shared_lock lock(session.map_mutex);
  auto found = semmap::localize(*session.mapping, input, prior, options);
  lock.unlock();
  job.answer.times_ms["localize"] = msSince(t0);
  if (!found.ok()) return refuse(found.error(), nullptr);
  if (const std::string why = whyNotFused(*found, options); !why.empty()) {
    return refuse(
        makeError(ErrorCode::kUnprocessable, "the frame was not fused: its localization is " + why),
        &*found);
  }
  if (found->frame != names.base_footprint) {
    return refuse(
        makeError(ErrorCode::kInternal, "the localization answered the pose of " + found->frame +
                                            ", not of " + names.base_footprint),
        &*found);
  }
  metrics_.add("semmap_localize_total", "result=\"ok\"");
  const LocalizeHypothesis& best = found->hypotheses.front();
  input.transforms.push_back({names.map, names.base_footprint, best.T_map_pose, false});
  input.covariance = best.covariance;
  job.localization = std::move(*found);
  return {};
}

Result<proto::Localization> Service::localize(const std::string& id, const proto::FrameParts& parts,
                                              const std::string& prior_part) {
  auto s = find(id);
  if (!s.ok()) return s.error();
  std::optional<PosePrior> prior;
  if (!prior_part.empty()) {
    proto::LocalizePrior p;
    if (Status st = proto::fromJson(proto::parseRequestJson(prior_part), p); !st.ok()) {
      return st.error();
    }
    prior = priorOf(p);
  }
  // As heavy as a frame (a segmentation and ICP), so it takes a place in the frame queue.
  if (Status st = admitFrame(); !st.ok()) return st.error();
  InFlight in_flight{in_flight_};
  FrameJob job{**s, parts, Clock::now(), nullptr, {}, std::nullopt, {}, {}, {}, std::nullopt};
  if (Status st = decodeStage(job); !st.ok()) return st.error();
  if (Status st = segment2dStage(job); !st.ok()) return st.error();
  Session& session = **s;
  // The pose the robot believes (an edge from the map or odom frame) is what is sought: it
  // comes as the prior, not as a transform.
  dropBeliefEdges(job.decoded.input.transforms, session.settings.config.frames);
  if (job.decoded.localize_prior) {
    if (prior) {
      return makeError(ErrorCode::kInvalidArgument,
                       "a prior comes either as the prior part or as meta.localize_prior");
    }
    prior = priorOf(*job.decoded.localize_prior);
  }
  std::shared_lock lock(session.map_mutex);
  auto answer = semmap::localize(*session.mapping, job.decoded.input, prior);
  lock.unlock();
  session.events->publish("localized",
                          proto::toJson(localizedEvent("localize", job.decoded.input.stamp,
                                                       answer.ok() ? &*answer : nullptr,
                                                       answer.ok() ? "" : answer.error().message)));
  metrics_.add("semmap_localize_total", answer.ok() ? "result=\"ok\"" : "result=\"refused\"");
  if (!answer.ok()) return answer.error();
  return localizationOf(*answer);
}

}  // namespace semmap::server
