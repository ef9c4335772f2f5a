#include "semmap/eval/localize_eval.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>

namespace semmap::eval {
namespace {

constexpr double kDeg = M_PI / 180.0;

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

Eigen::Vector3d randomUnit(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Vector3d v;
  do {
    v = Eigen::Vector3d(g(rng), g(rng), g(rng));
  } while (v.norm() < 1e-6);
  return v.normalized();
}

// A prior wrong by a drawn offset: translation in map axes, rotation about the pose's origin.
PosePrior drawPrior(const Eigen::Isometry3d& truth, const LocalizeEvalOptions& o,
                    std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double t_m = o.prior_exact ? o.prior_m : o.prior_m * unit(rng);
  const double r_rad = (o.prior_exact ? 1.0 : 2.0 * unit(rng) - 1.0) * o.prior_deg * kDeg;
  Eigen::Vector3d dir = randomUnit(rng), axis = Eigen::Vector3d::UnitZ();
  if (o.planar) {
    dir.z() = 0.0;
    if (dir.norm() < 1e-6) dir = Eigen::Vector3d::UnitX();
    dir.normalize();
  } else {
    axis = randomUnit(rng);
  }
  PosePrior p;
  p.T_map_pose.linear() = Eigen::AngleAxisd(r_rad, axis).toRotationMatrix() * truth.linear();
  p.T_map_pose.translation() = truth.translation() + t_m * dir;
  const double st = std::max(1e-3, o.prior_sigma_share * o.prior_m);
  const double sr = std::max(1e-3, o.prior_sigma_share * o.prior_deg * kDeg);
  p.covariance = Covariance6d::Zero();
  p.covariance.diagonal() << st * st, st * st, st * st, sr * sr, sr * sr, sr * sr;
  return p;
}

}  // namespace

Result<LocalizeEvalReport> runLocalizeEval(const dataset::Sequence& sequence,
                                           const LocalizeEvalOptions& options) {
  const std::size_t total = sequence.frames.size();
  MapEvalOptions map_options = options.map;
  map_options.max_frames = options.first_half ? total / 2 : 0;
  auto mapped = runMapEval(sequence, map_options);
  if (!mapped.ok()) return mapped.error();
  const MappingSession& session = *mapped->session;
  LocalizeEvalReport report;
  report.data_dir = sequence.dir;
  report.map_frames = mapped->frames;
  report.map_objects = mapped->objects.size();

  const FrameNames& names = session.config().frames;
  std::mt19937_64 rng(options.seed);
  std::vector<double> errors_m, errors_deg, times_ms;
  const std::size_t first = options.first_half ? total / 2 : 0;
  for (std::size_t i = first; i < total; ++i) {
    if (options.max_frames > 0 && report.frames.size() >= options.max_frames) break;
    const dataset::SequenceFrame& f = sequence.frames[i];
    if (!f.T_world_camera) {
      return makeError(ErrorCode::kInvalidArgument,
                       "frame " + std::to_string(f.index) + " has no ground-truth pose");
    }
    auto loaded = dataset::loadFrame(sequence, i);
    if (!loaded.ok()) return loaded.error();
    const auto [T_map_base, T_base_sensor] = splitCameraPose(*f.T_world_camera);
    const Eigen::Isometry3d truth = options.planar ? T_map_base : *f.T_world_camera;
    FrameInput in;
    in.stamp = 0.1 * static_cast<double>(f.index);
    in.cloud = std::move(loaded->cloud);
    in.mask = std::move(loaded->mask);
    // The session's tree has base_footprint -> base_link; the sensor hangs from base_link.
    if (options.planar) in.transforms = {{names.base_link, names.sensor, T_base_sensor, false}};
    std::optional<PosePrior> prior;
    LocalizeEvalFrame out;
    out.index = f.index;
    if (options.with_prior) {
      prior = drawPrior(truth, options, rng);
      const Vector6d d = poseDifference(truth, prior->T_map_pose);
      out.prior_error_m = d.head<3>().norm();
      out.prior_error_deg = d.tail<3>().norm() / kDeg;
    }
    LocalizeOptions lo = options.localize;
    lo.dof = options.planar ? LocalizeDof::kPlanar : LocalizeDof::kFull;
    const auto start = std::chrono::steady_clock::now();
    auto answer = localize(session, in, prior, lo);
    out.ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    times_ms.push_back(out.ms);
    if (!answer.ok()) {
      if (answer.error().code != ErrorCode::kUnprocessable) {
        return makeError(answer.error().code,
                         "frame " + std::to_string(f.index) + ": " + answer.error().message);
      }
      out.refused = true;
      out.refusal = answer.error().message;
      ++report.refused;
      report.frames.push_back(out);
      continue;
    }
    const LocalizeHypothesis& best = answer->hypotheses.front();
    const Vector6d d = poseDifference(truth, best.T_map_pose);
    out.accepted = answer->accepted;
    out.ambiguous = answer->ambiguous;
    out.error_m = d.head<3>().norm();
    out.error_deg = d.tail<3>().norm() / kDeg;
    out.score = best.score;
    out.matches = best.matches.size();
    if (!out.accepted) {
      ++report.refused;
    } else if (out.ambiguous) {
      ++report.ambiguous;
    } else {
      ++report.localized;
      errors_m.push_back(out.error_m);
      errors_deg.push_back(out.error_deg);
      report.max_error_m = std::max(report.max_error_m, out.error_m);
      report.max_error_deg = std::max(report.max_error_deg, out.error_deg);
      if (out.error_m > options.wrong_m || out.error_deg > options.wrong_deg) ++report.wrong;
    }
    report.frames.push_back(out);
  }
  report.median_error_m = median(errors_m);
  report.median_error_deg = median(errors_deg);
  report.median_ms = median(times_ms);
  for (double t : times_ms) report.max_ms = std::max(report.max_ms, t);
  return report;
}

std::string toTable(const LocalizeEvalReport& r, bool per_frame) {
  std::ostringstream s;
  s << std::fixed;
  s << "map: " << r.map_frames << " frames, " << r.map_objects << " objects; localized "
    << r.frames.size() << " frames\n\n";
  s << "| localized | ambiguous | refused | wrong | median error | max error | median ms | max "
       "ms |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  const double share = r.frames.empty() ? 0.0 : 100.0 * r.localized / r.frames.size();
  s << std::setprecision(1) << "| " << r.localized << " (" << share << " %) | " << r.ambiguous
    << " | " << r.refused << " | " << r.wrong << " | " << std::setprecision(1)
    << 100.0 * r.median_error_m << " cm, " << std::setprecision(2) << r.median_error_deg
    << " deg | " << std::setprecision(1) << 100.0 * r.max_error_m << " cm, " << std::setprecision(2)
    << r.max_error_deg << " deg | " << std::setprecision(1) << r.median_ms << " | " << r.max_ms
    << " |\n";
  if (per_frame) {
    s << "\n| frame | answer | error cm | error deg | score | matches | prior cm | prior deg | ms "
         "|\n| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for (const LocalizeEvalFrame& f : r.frames) {
      const char* what = f.refused     ? "refused"
                         : !f.accepted ? "not accepted"
                         : f.ambiguous ? "ambiguous"
                                       : "localized";
      s << "| " << f.index << " | " << what << " | " << std::setprecision(1) << 100.0 * f.error_m
        << " | " << std::setprecision(2) << f.error_deg << " | " << f.score << " | " << f.matches
        << " | " << std::setprecision(1) << 100.0 * f.prior_error_m << " | " << f.prior_error_deg
        << " | " << f.ms << " |";
      if (f.refused) s << " " << f.refusal;
      s << "\n";
    }
  }
  return s.str();
}

std::string toJson(const LocalizeEvalReport& r) {
  nlohmann::json frames = nlohmann::json::array();
  for (const LocalizeEvalFrame& f : r.frames) {
    frames.push_back({{"index", f.index},
                      {"refused", f.refused},
                      {"refusal", f.refusal},
                      {"accepted", f.accepted},
                      {"ambiguous", f.ambiguous},
                      {"error_m", f.error_m},
                      {"error_deg", f.error_deg},
                      {"score", f.score},
                      {"matches", f.matches},
                      {"prior_error_m", f.prior_error_m},
                      {"prior_error_deg", f.prior_error_deg},
                      {"ms", f.ms}});
  }
  return nlohmann::json{{"data", r.data_dir},
                        {"map_frames", r.map_frames},
                        {"map_objects", r.map_objects},
                        {"localized", r.localized},
                        {"ambiguous", r.ambiguous},
                        {"refused", r.refused},
                        {"wrong", r.wrong},
                        {"median_error_m", r.median_error_m},
                        {"median_error_deg", r.median_error_deg},
                        {"max_error_m", r.max_error_m},
                        {"max_error_deg", r.max_error_deg},
                        {"median_ms", r.median_ms},
                        {"max_ms", r.max_ms},
                        {"frames", frames}}
      .dump();
}

}  // namespace semmap::eval
