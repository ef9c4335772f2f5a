#include "semmap/localization/localize.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>

#include <Eigen/Eigenvalues>

namespace semmap {
namespace {

double msSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

std::vector<int> axesOf(PoseDof dof) {
  return dof == PoseDof::kPlanar ? std::vector<int>{0, 1, 5} : std::vector<int>{0, 1, 2, 3, 4, 5};
}

// The prior's information matrix on the estimated axes, or an error when it has none there.
Result<Eigen::MatrixXd> priorInformation(const Covariance6d& covariance, PoseDof dof) {
  if (Status s = validateCovariance(covariance); !s.ok()) {
    return makeError(ErrorCode::kInvalidArgument, "prior covariance: " + s.error().message);
  }
  const std::vector<int> axes = axesOf(dof);
  const int k = static_cast<int>(axes.size());
  Eigen::MatrixXd C(k, k);
  for (int a = 0; a < k; ++a) {
    for (int b = 0; b < k; ++b) C(a, b) = covariance(axes[a], axes[b]);
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(C);
  if (eig.info() != Eigen::Success || !(eig.eigenvalues().minCoeff() > 1e-12)) {
    return makeError(ErrorCode::kInvalidArgument,
                     std::string("prior covariance: it must be positive definite in ") +
                         (dof == PoseDof::kPlanar ? "x, y and yaw" : "all six axes"));
  }
  return Eigen::MatrixXd(eig.eigenvectors() * eig.eigenvalues().cwiseInverse().asDiagonal() *
                         eig.eigenvectors().transpose());
}

double mahalanobis(const Eigen::Isometry3d& prior, const Eigen::Isometry3d& pose,
                   const Eigen::MatrixXd& information, PoseDof dof) {
  const Vector6d d = poseDifference(prior, pose);
  const std::vector<int> axes = axesOf(dof);
  Eigen::VectorXd v(static_cast<int>(axes.size()));
  for (std::size_t a = 0; a < axes.size(); ++a) v(static_cast<int>(a)) = d(axes[a]);
  return std::sqrt(std::max(0.0, v.dot(information * v)));
}

// Whether two poses are the same hypothesis.
bool samePose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  const Vector6d d = poseDifference(a, b);
  return d.head<3>().norm() < 0.25 && d.tail<3>().norm() < 10.0 * M_PI / 180.0;
}

std::string neededText(std::size_t matched, std::size_t needed, bool prior, PoseDof dof) {
  return std::to_string(matched) + (matched == 1 ? " detection matches" : " detections match") +
         " a map object of its class; " + std::to_string(needed) + " needed " +
         (prior ? "with a prior"
                : (dof == PoseDof::kPlanar ? "without a prior (x, y, yaw)"
                                           : "without a prior (6 DoF)"));
}

}  // namespace

Status validate(const LocalizeOptions& o) {
  if (o.max_hypotheses < 1 || o.max_hypotheses > 20) {
    return makeError(ErrorCode::kOutOfRange, "max_hypotheses must be in [1, 20]");
  }
  if (o.refined < 1 || o.refined > 100) {
    return makeError(ErrorCode::kOutOfRange, "refined must be in [1, 100]");
  }
  if (!(o.accept_score >= 0.0 && o.accept_score <= 1.0)) {
    return makeError(ErrorCode::kOutOfRange, "accept_score must be in [0, 1]");
  }
  if (!(o.ambiguity_ratio > 0.0 && o.ambiguity_ratio <= 1.0)) {
    return makeError(ErrorCode::kOutOfRange, "ambiguity_ratio must be in (0, 1]");
  }
  if (!(o.max_sigma_m > 0.0) || !(o.max_sigma_deg > 0.0)) {
    return makeError(ErrorCode::kOutOfRange, "max_sigma_m and max_sigma_deg must be positive");
  }
  if (!(o.prior_sigmas > 0.0)) {
    return makeError(ErrorCode::kOutOfRange, "prior_sigmas must be positive");
  }
  const HypothesisOptions& h = o.hypotheses;
  if (!(h.centroid_gate_m > 0.0) || !(h.centroid_sigma_m > 0.0) || !(h.box_margin_m >= 0.0) ||
      !(h.extent_slack_m >= 0.0) || h.support_cells < 0 || h.support_cells > 3) {
    return makeError(ErrorCode::kOutOfRange, "hypothesis options out of range");
  }
  return validate(o.segmenter);
}

Result<LocalizeAnswer> localize(const SemanticMap& map, const std::vector<SemanticObject>& objects,
                                const FrameTree& statics, const FrameInput& frame,
                                const std::optional<PosePrior>& prior,
                                const LocalizeOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  if (Status s = validate(options); !s.ok()) return s.error();
  const FrameNames& names = options.frames;
  constexpr std::size_t kMaxTransforms = 64;
  if (frame.transforms.size() > kMaxTransforms) {
    return makeError(ErrorCode::kOutOfRange, "more than 64 transforms in one frame");
  }
  FrameTree tree = statics;
  tree.clearDynamic();
  for (const FrameEdge& e : frame.transforms) {
    if (Status s = tree.setDynamic(e.parent, e.child, e.T_parent_child); !s.ok()) return s.error();
  }
  // The mounting: base_footprint -> sensor, when the tree knows it.
  std::optional<Eigen::Isometry3d> T_base_sensor;
  if (tree.hasFrame(names.base_footprint) && tree.hasFrame(names.sensor)) {
    auto m = tree.lookup(names.base_footprint, names.sensor);
    if (m.ok()) T_base_sensor = *m;
  }
  if (options.dof == LocalizeDof::kPlanar && !T_base_sensor) {
    return makeError(ErrorCode::kInvalidArgument, "a planar localization needs the mounting " +
                                                      names.base_footprint + " -> " + names.sensor +
                                                      " among the static transforms");
  }
  const PoseDof dof =
      options.dof == LocalizeDof::kFull || !T_base_sensor ? PoseDof::kFull : PoseDof::kPlanar;
  LocalizeAnswer answer;
  answer.planar = dof == PoseDof::kPlanar;
  answer.frame = T_base_sensor ? names.base_footprint : names.sensor;
  answer.T_pose_sensor = T_base_sensor.value_or(Eigen::Isometry3d::Identity());

  Eigen::MatrixXd information;
  if (prior) {
    auto info = priorInformation(prior->covariance, dof);
    if (!info.ok()) return info.error();
    information = std::move(*info);
    if (Status s = validateRigid(prior->T_map_pose); !s.ok()) {
      return makeError(ErrorCode::kInvalidArgument, "prior pose: " + s.error().message);
    }
  }

  // 1. The detections in 3D, as the session segments them.
  SegmenterOptions seg = options.segmenter;
  std::optional<Plane> floor_S;
  if (seg.support_plane.mode == SupportPlaneOptions::Mode::kGiven) {
    if (T_base_sensor) {
      floor_S = floorPlaneInCamera(*T_base_sensor);
    } else {
      seg.support_plane.mode = SupportPlaneOptions::Mode::kRansac;  // no floor without a mounting
    }
  }
  auto segmenter = createSegmenter(options.method, seg);
  if (!segmenter.ok()) return segmenter.error();
  auto seg_start = std::chrono::steady_clock::now();
  auto segmentation = segmentFrame(**segmenter, frame.cloud, frame.mask, map.registry(), floor_S);
  if (!segmentation.ok() && seg.support_plane.mode == SupportPlaneOptions::Mode::kRansac &&
      segmentation.error().code != ErrorCode::kInvalidArgument) {
    seg.support_plane.mode = SupportPlaneOptions::Mode::kOff;  // no floor found in view
    segmenter = createSegmenter(options.method, seg);
    if (!segmenter.ok()) return segmenter.error();
    segmentation = segmentFrame(**segmenter, frame.cloud, frame.mask, map.registry(), floor_S);
  }
  if (!segmentation.ok()) return segmentation.error();
  answer.segmentation_ms = msSince(seg_start);
  const Eigen::Isometry3f T_P_S = answer.T_pose_sensor.cast<float>();
  const auto seg_voxel = static_cast<float>(seg.voxel_m);
  std::vector<LocalizeDetection> detections;
  for (const Detection3D& d : segmentation->detections) {
    if (d.dropped() || d.voxels.empty()) continue;
    LocalizeDetection det;
    det.instance = d.instance.id;
    det.class_name = d.instance.class_name;
    det.points_P.reserve(d.voxels.size());
    for (const VoxelKey& v : d.voxels) {
      const Eigen::Vector3f c = voxelCentre(v, seg_voxel);
      // The map keeps nothing below the floor (see MappingSession::prepare).
      if (floor_S && floor_S->signedDistance(c.cast<double>()) < 0.0) continue;
      const Eigen::Vector3f p = T_P_S * c;
      det.points_P.push_back(p);
      det.box_P.extend(p);
    }
    if (det.points_P.empty()) continue;
    det.centroid_P = T_P_S * d.centroid_C;
    detections.push_back(std::move(det));
  }
  answer.detections = detections.size();

  // 2. Class-consistent correspondences, gated by the prior when there is one.
  const HypothesisOptions& ho = options.hypotheses;
  double gate_m = ho.centroid_gate_m;
  std::optional<Eigen::Isometry3d> T_prior;
  if (prior) {
    T_prior = prior->T_map_pose;
    const Vector6d sd = prior->covariance.diagonal().cwiseMax(0.0).cwiseSqrt();
    double range = 0.0;
    for (const LocalizeDetection& d : detections)
      range = std::max<double>(range, d.centroid_P.norm());
    gate_m += options.prior_sigmas * (sd.head<3>().norm() + sd.tail<3>().norm() * range);
  }
  const std::vector<Correspondence> corr =
      classCorrespondences(detections, objects, ho, T_prior, gate_m);
  answer.matched = matchedDetections(corr);
  const std::size_t needed = prior ? 1 : (dof == PoseDof::kPlanar ? 2 : 3);
  if (answer.matched < needed) {
    return makeError(
        ErrorCode::kUnprocessable,
        "too few objects: " + neededText(answer.matched, needed, prior.has_value(), dof));
  }

  // 3. Hypotheses: minimal sets, and the prior with its shifts onto each correspondence.
  std::vector<Eigen::Isometry3d> hyps = makeHypotheses(detections, objects, corr, dof, ho);
  if (prior) {
    hyps.push_back(prior->T_map_pose);
    for (const Correspondence& c : corr) {
      Eigen::Isometry3d T = prior->T_map_pose;
      Eigen::Vector3d shift =
          (objects[c.object].centroid - T_prior->cast<float>() * detections[c.detection].centroid_P)
              .cast<double>();
      if (dof == PoseDof::kPlanar) shift.z() = 0.0;
      T.pretranslate(shift);
      hyps.push_back(T);
    }
    hyps.erase(std::remove_if(hyps.begin(), hyps.end(),
                              [&](const Eigen::Isometry3d& T) {
                                return mahalanobis(*T_prior, T, information, dof) >
                                       options.prior_sigmas;
                              }),
               hyps.end());
  }

  // 4. Quick scores, the distinct best kept; 5. each refined and scored on the cells.
  std::vector<std::pair<double, std::size_t>> ranked;
  for (std::size_t i = 0; i < hyps.size(); ++i) {
    ranked.emplace_back(preScore(objects, detections, hyps[i], ho), i);
  }
  std::stable_sort(ranked.begin(), ranked.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  std::vector<Eigen::Isometry3d> seeds;
  for (const auto& [s, i] : ranked) {
    if (static_cast<int>(seeds.size()) >= options.refined) break;
    bool dup = false;
    for (const Eigen::Isometry3d& t : seeds) dup = dup || samePose(t, hyps[i]);
    if (!dup) seeds.push_back(hyps[i]);
  }
  const ObjectCells cells = objectCells(map);
  std::vector<LocalizeHypothesis> refined;
  for (const Eigen::Isometry3d& seed : seeds) {
    const HypothesisScore initial = scoreHypothesis(map, objects, detections, seed, ho);
    if (initial.matches.empty()) continue;
    std::vector<Eigen::Vector3f> source, target;
    std::set<std::uint32_t> used;
    std::vector<std::pair<std::size_t, std::size_t>> spans;  // detection's points in source
    for (const LocalizeMatch& m : initial.matches) {
      const std::vector<Eigen::Vector3f>* c = cells.find(m.object);
      if (c == nullptr) continue;
      // Every object of the match's class: a view may span two instances of one class.
      for (const SemanticObject& o : objects) {
        if (o.class_name != m.class_name || !used.insert(o.id).second) continue;
        if (const std::vector<Eigen::Vector3f>* oc = cells.find(o.id)) {
          target.insert(target.end(), oc->begin(), oc->end());
        }
      }
      for (const LocalizeDetection& d : detections) {
        if (d.instance != m.instance) continue;
        spans.emplace_back(source.size(), d.points_P.size());
        source.insert(source.end(), d.points_P.begin(), d.points_P.end());
      }
    }
    auto r = refinePose(source, target, seed, dof, options.refine);
    if (!r.ok()) continue;
    if (prior && mahalanobis(*T_prior, r->T_map_P, information, dof) > options.prior_sigmas) {
      continue;
    }
    HypothesisScore final_score = scoreHypothesis(map, objects, detections, r->T_map_P, ho);
    LocalizeHypothesis h;
    h.T_map_pose = r->T_map_P;
    h.covariance = r->covariance;
    h.score = final_score.score;
    h.fitness_m = r->fitness_m;
    h.converged = r->converged;
    // Residuals: of the points the refinement aligned, for the detections it used.
    for (LocalizeMatch& m : final_score.matches) {
      std::size_t span = 0;
      for (const LocalizeMatch& im : initial.matches) {
        if (im.instance == m.instance && cells.find(im.object) != nullptr) break;
        if (cells.find(im.object) != nullptr) ++span;
      }
      if (span < spans.size()) {
        double sum = 0.0;
        std::size_t count = 0;
        for (std::size_t i = 0; i < spans[span].second; ++i) {
          const float dist = r->distances_m[spans[span].first + i];
          if (std::isfinite(dist)) {
            sum += static_cast<double>(dist) * dist;
            ++count;
          }
        }
        if (count > 0) m.residual_m = std::sqrt(sum / static_cast<double>(count));
      }
    }
    h.matches = std::move(final_score.matches);
    refined.push_back(std::move(h));
  }
  std::stable_sort(
      refined.begin(), refined.end(),
      [](const LocalizeHypothesis& a, const LocalizeHypothesis& b) { return a.score > b.score; });
  for (LocalizeHypothesis& h : refined) {
    if (static_cast<int>(answer.hypotheses.size()) >= options.max_hypotheses) break;
    bool dup = false;
    for (const LocalizeHypothesis& t : answer.hypotheses) {
      dup = dup || samePose(t.T_map_pose, h.T_map_pose);
    }
    if (!dup) answer.hypotheses.push_back(std::move(h));
  }
  if (answer.hypotheses.empty()) {
    return makeError(ErrorCode::kUnprocessable,
                     "no pose agrees with the detections: " +
                         neededText(answer.matched, needed, prior.has_value(), dof) +
                         (prior ? ", within the prior's bound" : ""));
  }
  const LocalizeHypothesis& best = answer.hypotheses.front();
  answer.accepted =
      best.converged && best.score >= options.accept_score && best.matches.size() >= needed;
  answer.ambiguous = answer.hypotheses.size() > 1 &&
                     answer.hypotheses[1].score >= options.ambiguity_ratio * best.score;
  answer.total_ms = msSince(start);
  return answer;
}

Result<LocalizeAnswer> localize(const MappingSession& session, const FrameInput& frame,
                                const std::optional<PosePrior>& prior, LocalizeOptions options) {
  const SessionConfig& c = session.config();
  options.method = c.method;
  options.segmenter = c.segmenter;
  options.frames = c.frames;
  return localize(session.map(), session.objects().objects(), session.frameTree(), frame, prior,
                  options);
}

}  // namespace semmap
