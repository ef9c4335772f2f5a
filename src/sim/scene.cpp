#include "semmap/sim/scene.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "semmap/core/class_registry.h"

namespace semmap::sim {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Part box(const Eigen::Vector3d& offset, const Eigen::Vector3d& half) {
  return Part{Part::Shape::kBox, offset, half};
}
Part cylinder(const Eigen::Vector3d& offset, double radius, double half_height) {
  return Part{Part::Shape::kCylinder, offset, Eigen::Vector3d(radius, radius, half_height)};
}

SceneObject object(std::uint32_t id, const std::string& cls, const Eigen::Vector2d& xy, double yaw,
                   std::vector<Part> parts) {
  SceneObject o;
  o.id = id;
  o.class_name = cls;
  o.yaw_rad = yaw;
  o.parts = std::move(parts);
  o.centre_W = Eigen::Vector3d(xy.x(), xy.y(), 0.0);
  updateBounds(o);
  // Stand the object on the floor: its lowest point at z = 0.
  double z_min = kInf;
  for (const Part& p : o.parts) z_min = std::min(z_min, p.offset_m.z() - p.half_extents_m.z());
  o.centre_W.z() = -z_min;
  return o;
}

// Ray-box slab test in the box's frame; returns the entry distance and the entry normal.
bool hitBox(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& half,
            double& t_hit, Eigen::Vector3d& normal) {
  double t0 = 0.0;
  double t1 = kInf;
  int axis = -1;
  double sign = 0.0;
  for (int a = 0; a < 3; ++a) {
    if (std::fabs(d[a]) < 1e-12) {
      if (o[a] < -half[a] || o[a] > half[a]) return false;
      continue;
    }
    double ta = (-half[a] - o[a]) / d[a];
    double tb = (half[a] - o[a]) / d[a];
    double s = -1.0;
    if (ta > tb) {
      std::swap(ta, tb);
      s = 1.0;
    }
    if (ta > t0) {
      t0 = ta;
      axis = a;
      sign = s;
    }
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  if (axis < 0) return false;  // the camera is inside the box
  t_hit = t0;
  normal = Eigen::Vector3d::Zero();
  normal[axis] = sign;
  return true;
}

// Ray against a closed vertical cylinder (axis z) centred at the origin.
bool hitCylinder(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double r, double hh,
                 double& t_hit, Eigen::Vector3d& normal) {
  double best = kInf;
  Eigen::Vector3d best_n = Eigen::Vector3d::UnitZ();
  const double a = d.x() * d.x() + d.y() * d.y();
  if (a > 1e-12) {
    const double b = 2.0 * (o.x() * d.x() + o.y() * d.y());
    const double c = o.x() * o.x() + o.y() * o.y() - r * r;
    const double disc = b * b - 4.0 * a * c;
    if (disc >= 0.0) {
      const double t = (-b - std::sqrt(disc)) / (2.0 * a);
      const double z = o.z() + t * d.z();
      if (t > 0.0 && std::fabs(z) <= hh) {
        best = t;
        best_n = Eigen::Vector3d(o.x() + t * d.x(), o.y() + t * d.y(), 0.0).normalized();
      }
    }
  }
  if (std::fabs(d.z()) > 1e-12) {
    for (double cap : {hh, -hh}) {
      const double t = (cap - o.z()) / d.z();
      const Eigen::Vector3d p = o + t * d;
      if (t > 0.0 && t < best && p.x() * p.x() + p.y() * p.y() <= r * r) {
        best = t;
        best_n = Eigen::Vector3d(0.0, 0.0, cap > 0 ? 1.0 : -1.0);
      }
    }
  }
  if (!std::isfinite(best)) return false;
  t_hit = best;
  normal = best_n;
  return true;
}

double depthSigma(double z_m) { return 0.0012 + 0.0019 * (z_m - 0.4) * (z_m - 0.4); }

}  // namespace

void updateBounds(SceneObject& o) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(kInf);
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-kInf);
  for (const Part& p : o.parts) {
    lo = lo.cwiseMin(p.offset_m - p.half_extents_m);
    hi = hi.cwiseMax(p.offset_m + p.half_extents_m);
  }
  o.half_extents_m = 0.5 * (hi - lo);
  o.box_centre_m = 0.5 * (hi + lo);
}

Scene demoScene() {
  Scene s;
  s.half_x_m = 2.5;
  s.half_y_m = 2.5;
  using V = Eigen::Vector3d;
  using P = Eigen::Vector2d;
  auto& objs = s.objects;
  objs.push_back(object(1, "cabinet", P(0.9, 1.9), 0.0, {box(V::Zero(), V(0.40, 0.22, 0.27))}));
  objs.push_back(object(2, "oven", P(-0.8, 1.95), 0.0, {box(V::Zero(), V(0.30, 0.28, 0.25))}));
  objs.push_back(
      object(3, "tv", P(0.0, 2.3), 0.0,
             {box(V(0, 0, 0.35), V(0.45, 0.04, 0.28)), box(V(0, 0, -0.25), V(0.06, 0.06, 0.32))}));
  // A chair: seat, back and four legs, so that the floor shows between its legs.
  objs.push_back(
      object(4, "chair", P(-1.3, 0.6), 0.5,
             {box(V(0, 0, 0.0), V(0.22, 0.22, 0.025)), box(V(0, 0.20, 0.25), V(0.22, 0.02, 0.25)),
              box(V(0.19, 0.19, -0.22), V(0.02, 0.02, 0.2)),
              box(V(-0.19, 0.19, -0.22), V(0.02, 0.02, 0.2)),
              box(V(0.19, -0.19, -0.22), V(0.02, 0.02, 0.2)),
              box(V(-0.19, -0.19, -0.22), V(0.02, 0.02, 0.2))}));
  objs.push_back(object(5, "cup", P(0.35, 0.7), 0.0, {cylinder(V::Zero(), 0.06, 0.08)}));
  objs.push_back(
      object(6, "bottle", P(0.75, 0.55), 0.0,
             {cylinder(V(0, 0, -0.06), 0.05, 0.12), cylinder(V(0, 0, 0.1), 0.02, 0.05)}));
  objs.push_back(object(7, "box", P(-0.3, 0.9), 0.3, {box(V::Zero(), V(0.18, 0.14, 0.12))}));
  // A picture frame standing on the floor: the middle of its 2D mask is a hole (paper section 5).
  objs.push_back(
      object(8, "picture frame", P(1.6, 0.9), -0.6,
             {box(V(0, 0, 0.28), V(0.30, 0.03, 0.04)), box(V(0, 0, -0.28), V(0.30, 0.03, 0.04)),
              box(V(0.26, 0, 0), V(0.04, 0.03, 0.24)), box(V(-0.26, 0, 0), V(0.04, 0.03, 0.24))}));
  objs.push_back(
      object(9, "bottle", P(-0.05, 0.4), 0.0,
             {cylinder(V(0, 0, -0.05), 0.04, 0.10), cylinder(V(0, 0, 0.08), 0.015, 0.04)}));
  objs.push_back(object(10, "suitcase", P(-1.7, 1.6), 0.2, {box(V::Zero(), V(0.25, 0.12, 0.33))}));
  return s;
}

Scene instancesScene() {
  Scene s;
  s.half_x_m = 2.5;
  s.half_y_m = 2.5;
  using V = Eigen::Vector3d;
  using P = Eigen::Vector2d;
  auto& objs = s.objects;
  // Chairs 0.44 m wide, 0.44 m apart: seats and backs touch their neighbours'.
  auto chair = [](std::uint32_t id, double x) {
    return object(
        id, "chair", P(x, 1.3), 0.0,
        {box(V(0, 0, 0.0), V(0.22, 0.22, 0.025)), box(V(0, 0.20, 0.25), V(0.22, 0.02, 0.25)),
         box(V(0.19, 0.19, -0.22), V(0.02, 0.02, 0.2)),
         box(V(-0.19, 0.19, -0.22), V(0.02, 0.02, 0.2)),
         box(V(0.19, -0.19, -0.22), V(0.02, 0.02, 0.2)),
         box(V(-0.19, -0.19, -0.22), V(0.02, 0.02, 0.2))});
  };
  for (int i = 0; i < 4; ++i)
    objs.push_back(chair(static_cast<std::uint32_t>(i + 1), -0.66 + 0.44 * i));
  // Bottles of radius 4 cm, centres 10 cm apart: a 2 cm gap.
  for (int i = 0; i < 2; ++i) {
    objs.push_back(
        object(static_cast<std::uint32_t>(5 + i), "bottle", P(1.3 + 0.10 * i, 0.5), 0.0,
               {cylinder(V(0, 0, -0.05), 0.04, 0.10), cylinder(V(0, 0, 0.08), 0.015, 0.04)}));
  }
  // A table 0.75 m high, its top 0.9 x 0.6 m, and a cup standing on it.
  objs.push_back(object(
      7, "dining table", P(-1.4, 0.4), 0.0,
      {box(V(0, 0, 0.35), V(0.45, 0.30, 0.025)), box(V(0.41, 0.26, -0.025), V(0.03, 0.03, 0.35)),
       box(V(-0.41, 0.26, -0.025), V(0.03, 0.03, 0.35)),
       box(V(0.41, -0.26, -0.025), V(0.03, 0.03, 0.35)),
       box(V(-0.41, -0.26, -0.025), V(0.03, 0.03, 0.35))}));
  SceneObject cup = object(8, "cup", P(-1.3, 0.35), 0.0, {cylinder(V::Zero(), 0.05, 0.06)});
  cup.centre_W.z() += 0.75;
  objs.push_back(cup);
  // A tv on its stand, its back 1 cm from the far wall.
  objs.push_back(
      object(9, "tv", P(0.3, s.half_y_m - 0.05), 0.0,
             {box(V(0, 0, 0.35), V(0.45, 0.04, 0.28)), box(V(0, 0, -0.25), V(0.06, 0.04, 0.32))}));
  return s;
}

Eigen::Isometry3d lookAt(const Eigen::Vector3d& eye_W, const Eigen::Vector3d& target_W) {
  const Eigen::Vector3d z = (target_W - eye_W).normalized();
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ());
  if (x.norm() < 1e-9) x = Eigen::Vector3d::UnitX();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = eye_W;
  return T;
}

std::vector<Eigen::Isometry3d> orbit(const Eigen::Vector3d& centre_W, double radius_m,
                                     double height_m, double start_rad, double end_rad, int n) {
  std::vector<Eigen::Isometry3d> out;
  for (int i = 0; i < n; ++i) {
    const double a = n > 1 ? start_rad + (end_rad - start_rad) * i / (n - 1) : start_rad;
    const Eigen::Vector3d eye(centre_W.x() + radius_m * std::cos(a),
                              centre_W.y() + radius_m * std::sin(a), height_m);
    out.push_back(lookAt(eye, centre_W));
  }
  return out;
}

std::vector<Eigen::Isometry3d> demoTrajectory(int n) {
  return orbit(Eigen::Vector3d(0.0, 1.2, 0.3), 3.0, 1.3, -M_PI / 2 - 0.5, -M_PI / 2 + 0.5, n);
}

std::vector<Eigen::Isometry3d> instancesTrajectory(int n) {
  return orbit(Eigen::Vector3d(0.0, 1.2, 0.4), 3.2, 1.6, -M_PI / 2 - 0.6, -M_PI / 2 + 0.6, n);
}

RenderedFrame renderFrame(const Scene& scene, const Eigen::Isometry3d& T_world_camera,
                          const RenderOptions& options, std::uint64_t noise_seed) {
  const PinholeIntrinsics& K = options.intrinsics;
  const std::size_t n = static_cast<std::size_t>(K.width) * static_cast<std::size_t>(K.height);
  RenderedFrame f;
  f.colour = ColourImage{K.width, K.height, std::vector<Rgb>(n)};
  f.depth = DepthImage{K.width, K.height, std::vector<float>(n)};
  f.gt_ids.assign(n, 0);
  const ClassRegistry classes;
  const Eigen::Matrix3d R = T_world_camera.linear();
  const Eigen::Vector3d eye = T_world_camera.translation();
  const Eigen::Vector3d light = Eigen::Vector3d(0.3, -0.5, 1.0).normalized();

  // Each part in its own frame, once: rotation world->part and the eye in the part's frame.
  struct PartFrame {
    const Part* part;
    std::uint32_t id;
    Rgb colour;
    Eigen::Matrix3d R_part_world;
    Eigen::Vector3d eye_part;
  };
  std::vector<PartFrame> frames;
  for (const SceneObject& o : scene.objects) {
    const Eigen::Matrix3d R_W_O =
        Eigen::AngleAxisd(o.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    for (const Part& p : o.parts) {
      const Eigen::Vector3d centre = o.centre_W + R_W_O * p.offset_m;
      frames.push_back({&p, o.id, classes.colourOf(o.class_name), R_W_O.transpose(),
                        R_W_O.transpose() * (eye - centre)});
    }
  }

  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < K.height; ++v) {
    for (int u = 0; u < K.width; ++u) {
      const Eigen::Vector3d ray_C((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);  // z = 1: t is depth
      const Eigen::Vector3d d = R * ray_C;
      double best = kInf;
      Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
      std::uint32_t id = 0;
      Rgb base{200, 200, 200};
      // Floor.
      if (d.z() < -1e-12) {
        const double t = -eye.z() / d.z();
        if (t > 0.0) {
          best = t;
          const Eigen::Vector3d p = eye + t * d;
          const bool dark = (static_cast<int>(std::floor(p.x() / 0.25)) +
                             static_cast<int>(std::floor(p.y() / 0.25))) %
                                2 ==
                            0;
          base = dark ? Rgb{120, 110, 100} : Rgb{170, 160, 150};
          normal = Eigen::Vector3d::UnitZ();
        }
      }
      // Walls.
      const double walls[4][2] = {
          {0, scene.half_x_m}, {0, -scene.half_x_m}, {1, scene.half_y_m}, {1, -scene.half_y_m}};
      for (const auto& w : walls) {
        const int a = static_cast<int>(w[0]);
        if (std::fabs(d[a]) < 1e-12) continue;
        const double t = (w[1] - eye[a]) / d[a];
        if (t > 0.0 && t < best) {
          best = t;
          base = Rgb{210, 205, 190};
          normal = Eigen::Vector3d::Zero();
          normal[a] = w[1] > 0 ? -1.0 : 1.0;
        }
      }
      for (const PartFrame& pf : frames) {
        const Eigen::Vector3d dp = pf.R_part_world * d;
        double t = 0.0;
        Eigen::Vector3d nrm;
        const bool hit = pf.part->shape == Part::Shape::kBox
                             ? hitBox(pf.eye_part, dp, pf.part->half_extents_m, t, nrm)
                             : hitCylinder(pf.eye_part, dp, pf.part->half_extents_m.x(),
                                           pf.part->half_extents_m.z(), t, nrm);
        if (hit && t > 0.0 && t < best) {
          best = t;
          id = pf.id;
          base = pf.colour;
          normal = pf.R_part_world.transpose() * nrm;
        }
      }
      const std::size_t i = static_cast<std::size_t>(v) * K.width + u;
      const double shade = 0.55 + 0.45 * std::fabs(normal.dot(light));
      auto sh = [shade](std::uint8_t c) {
        return static_cast<std::uint8_t>(std::clamp(c * shade, 0.0, 255.0));
      };
      f.colour.pixels[i] = Rgb{sh(base.r), sh(base.g), sh(base.b)};
      if (std::isfinite(best) && best <= options.max_depth_m) {
        f.depth.depth_m[i] = static_cast<float>(best);
        f.gt_ids[i] = id;
      } else {
        f.depth.depth_m[i] = nan;
      }
    }
  }

  std::mt19937_64 rng(noise_seed);
  // Flying pixels: at a depth edge the sensor often returns a depth between the two surfaces.
  if (options.flying_pixel_share > 0.0) {
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const std::vector<float> clean = f.depth.depth_m;
    for (int v = 1; v + 1 < K.height; ++v) {
      for (int u = 1; u + 1 < K.width; ++u) {
        const std::size_t i = static_cast<std::size_t>(v) * K.width + u;
        const float z = clean[i];
        if (!std::isfinite(z)) continue;
        float far = z;
        for (std::size_t j : {i - 1, i + 1, i - K.width, i + K.width}) {
          if (std::isfinite(clean[j])) far = std::max(far, clean[j]);
        }
        if (far - z > 0.05f && unit(rng) < options.flying_pixel_share) {
          f.depth.depth_m[i] = static_cast<float>(z + unit(rng) * (far - z));
          f.gt_ids[i] = 0;  // a point in mid-air belongs to no object
        }
      }
    }
  }
  if (options.depth_noise) {
    std::normal_distribution<double> gauss(0.0, 1.0);
    for (float& z : f.depth.depth_m) {
      if (std::isfinite(z)) z = static_cast<float>(z + depthSigma(z) * gauss(rng));
    }
  }
  // Quantize as a 16-bit depth PNG would.
  for (float& z : f.depth.depth_m) {
    if (!std::isfinite(z)) continue;
    const double q = std::round(z * options.depth_scale);
    z = (q <= 0.0 || q > 65535.0) ? nan : static_cast<float>(q / options.depth_scale);
  }
  return f;
}

OccupancyGrid floorPlan(const Scene& scene, double resolution_m) {
  OccupancyGrid g;
  g.resolution_m = resolution_m;
  const double margin = 2.0 * resolution_m;
  g.origin = Eigen::Vector3d(-scene.half_x_m - margin, -scene.half_y_m - margin, 0.0);
  g.width = static_cast<int>(std::ceil(2.0 * (scene.half_x_m + margin) / resolution_m));
  g.height = static_cast<int>(std::ceil(2.0 * (scene.half_y_m + margin) / resolution_m));
  g.cells.assign(static_cast<std::size_t>(g.width) * static_cast<std::size_t>(g.height),
                 CellState::kFree);
  for (int cy = 0; cy < g.height; ++cy) {
    for (int cx = 0; cx < g.width; ++cx) {
      const Eigen::Vector2d p = g.cellCentre(cx, cy);
      bool occupied = std::abs(p.x()) >= scene.half_x_m - resolution_m ||
                      std::abs(p.y()) >= scene.half_y_m - resolution_m;
      for (const SceneObject& o : scene.objects) {
        if (occupied) break;
        // The cell centre in the object's frame, against its box.
        const Eigen::Rotation2Dd R(o.yaw_rad);
        const Eigen::Vector2d local =
            R.inverse() * (p - o.centre_W.head<2>()) - o.box_centre_m.head<2>();
        occupied = std::abs(local.x()) <= o.half_extents_m.x() &&
                   std::abs(local.y()) <= o.half_extents_m.y();
      }
      g.cells[static_cast<std::size_t>(cy) * static_cast<std::size_t>(g.width) +
              static_cast<std::size_t>(cx)] = occupied ? CellState::kOccupied : CellState::kFree;
    }
  }
  return g;
}

}  // namespace semmap::sim
