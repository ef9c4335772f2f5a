#include "semmap/geometry/frame_tree.h"

#include <cmath>
#include <cstddef>
#include <iterator>
#include <sstream>
#include <utility>

namespace semmap {
namespace {

constexpr std::size_t kMaxFrameNameLength = 128;

bool frameNameChar(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '/' || c == '.' || c == '-';
}

/// A name as it appears in a message: quoted, cut after 64 characters, and with characters that
/// are not printable ASCII shown as '?', so that a malformed name cannot garble the message.
std::string quoted(std::string_view name) {
  constexpr std::size_t kShown = 64;
  std::string out = "'";
  for (std::size_t i = 0; i < name.size() && i < kShown; ++i) {
    const char c = name[i];
    out += (c >= 0x20 && c < 0x7f) ? c : '?';
  }
  out += name.size() > kShown ? "...'" : "'";
  return out;
}

std::string edgeName(const std::string& parent, const std::string& child) {
  return parent + " -> " + child;
}

std::string formatNumber(double value) {
  std::ostringstream out;
  out.precision(3);
  out << value;
  return out.str();
}

/// What makes T not rigid, empty when it is.
std::string rigidProblem(const Eigen::Isometry3d& T, double tolerance) {
  const Eigen::Matrix4d& M = T.matrix();
  if (!M.allFinite()) return "it has a NaN or infinite entry";
  const double last_row_error =
      (M.row(3) - Eigen::RowVector4d(0.0, 0.0, 0.0, 1.0)).cwiseAbs().maxCoeff();
  if (!(last_row_error <= tolerance)) return "its last row is not (0, 0, 0, 1)";
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  const double orthonormal_error =
      (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (!(orthonormal_error <= tolerance)) {
    return "rotation is not orthonormal (largest entry of |R^T R - I| is " +
           formatNumber(orthonormal_error) + "; scaled or sheared)";
  }
  const double det = R.determinant();
  if (!(std::fabs(det - 1.0) <= tolerance)) {
    return "rotation has determinant " + formatNumber(det) + " instead of +1 (a reflection)";
  }
  return {};
}

}  // namespace

bool validFrameName(std::string_view name) {
  if (name.empty() || name.size() > kMaxFrameNameLength) return false;
  if (name.front() == '/' || name.back() == '/') return false;
  for (const char c : name) {
    if (!frameNameChar(c)) return false;
  }
  return true;
}

Status validate(const FrameNames& names) {
  const std::pair<const char*, const std::string*> roles[] = {
      {"map", &names.map},
      {"odom", &names.odom},
      {"base_footprint", &names.base_footprint},
      {"base_link", &names.base_link},
      {"sensor", &names.sensor},
  };
  for (const auto& [role, name] : roles) {
    if (!validFrameName(*name)) {
      return makeError(ErrorCode::kInvalidArgument,
                       std::string("the ") + role + " frame name " + quoted(*name) +
                           " is not valid: use 1 to 128 characters from A-Z a-z 0-9 _ / . -, "
                           "not starting or ending with '/'");
    }
  }
  for (std::size_t i = 0; i < std::size(roles); ++i) {
    for (std::size_t j = i + 1; j < std::size(roles); ++j) {
      if (*roles[i].second == *roles[j].second) {
        return makeError(ErrorCode::kInvalidArgument,
                         std::string("the ") + roles[i].first + " and " + roles[j].first +
                             " frames have the same name " + quoted(*roles[i].second) +
                             "; the five frames must be distinct");
      }
    }
  }
  return {};
}

Status validateRigid(const Eigen::Isometry3d& T, double tolerance) {
  const std::string problem = rigidProblem(T, tolerance);
  if (!problem.empty()) {
    return makeError(ErrorCode::kInvalidArgument, "transform is not rigid: " + problem);
  }
  return {};
}

namespace {

/// The edge whose child is `child`, or nullptr.
template <typename Edges>
auto findParentEdge(Edges& edges, std::string_view child) -> decltype(&edges.front()) {
  for (auto& edge : edges) {
    if (edge.child == child) return &edge;
  }
  return nullptr;
}

Status setEdge(std::vector<FrameEdge>& edges, const std::string& parent, const std::string& child,
               const Eigen::Isometry3d& T_parent_child, bool is_static) {
  for (const std::string* name : {&parent, &child}) {
    if (!validFrameName(*name)) {
      return makeError(ErrorCode::kInvalidArgument,
                       "frame name " + quoted(*name) +
                           " is not valid: use 1 to 128 characters from A-Z a-z 0-9 _ / . -, "
                           "not starting or ending with '/'");
    }
  }
  if (parent == child) {
    return makeError(ErrorCode::kInvalidArgument,
                     "frame " + quoted(child) + " cannot be its own parent");
  }
  const std::string problem = rigidProblem(T_parent_child, 1e-6);
  if (!problem.empty()) {
    return makeError(ErrorCode::kInvalidArgument,
                     "transform " + edgeName(parent, child) + " is not rigid: " + problem);
  }
  if (FrameEdge* existing = findParentEdge(edges, child)) {
    if (existing->parent != parent) {
      return makeError(
          ErrorCode::kInvalidArgument,
          "frame " + quoted(child) + " already has parent " + quoted(existing->parent));
    }
    if (existing->is_static != is_static) {
      return makeError(ErrorCode::kInvalidArgument,
                       "transform " + edgeName(parent, child) + " is already set as a " +
                           (existing->is_static ? "static" : "dynamic") +
                           " transform; it cannot also be " + (is_static ? "static" : "dynamic"));
    }
    existing->T_parent_child = T_parent_child;
    return {};
  }
  // The tree has no loops, so walking up from `parent` ends at its root; meeting `child` on the
  // way means `parent` is already below `child`.
  for (const FrameEdge* up = findParentEdge(edges, parent); up != nullptr;
       up = findParentEdge(edges, up->parent)) {
    if (up->parent == child) {
      return makeError(ErrorCode::kInvalidArgument, "transform " + edgeName(parent, child) +
                                                        " would close a loop: " + quoted(parent) +
                                                        " is already below " + quoted(child));
    }
  }
  edges.push_back(FrameEdge{parent, child, T_parent_child, is_static});
  return {};
}

}  // namespace

Status FrameTree::setStatic(const std::string& parent, const std::string& child,
                            const Eigen::Isometry3d& T_parent_child) {
  return setEdge(edges_, parent, child, T_parent_child, true);
}

Status FrameTree::setDynamic(const std::string& parent, const std::string& child,
                             const Eigen::Isometry3d& T_parent_child) {
  return setEdge(edges_, parent, child, T_parent_child, false);
}

void FrameTree::clearDynamic() {
  std::vector<FrameEdge> kept;
  kept.reserve(edges_.size());
  for (FrameEdge& edge : edges_) {
    if (edge.is_static) kept.push_back(std::move(edge));
  }
  edges_ = std::move(kept);
}

bool FrameTree::hasFrame(std::string_view name) const {
  for (const FrameEdge& edge : edges_) {
    if (edge.parent == name || edge.child == name) return true;
  }
  return false;
}

Result<Eigen::Isometry3d> FrameTree::lookup(const std::string& target,
                                            const std::string& source) const {
  for (const std::string* name : {&target, &source}) {
    if (!hasFrame(*name)) {
      return makeError(ErrorCode::kNotFound, "unknown frame " + quoted(*name));
    }
  }
  if (target == source) return Eigen::Isometry3d::Identity();

  // Every ancestor of `source` (itself first) with T_ancestor_source.
  struct Ancestor {
    const std::string* frame;
    Eigen::Isometry3d T_frame_start;
  };
  const auto ancestors = [this](const std::string& start) {
    std::vector<Ancestor> chain{{&start, Eigen::Isometry3d::Identity()}};
    for (const FrameEdge* up = findParentEdge(edges_, start); up != nullptr;
         up = findParentEdge(edges_, up->parent)) {
      chain.push_back({&up->parent, up->T_parent_child * chain.back().T_frame_start});
    }
    return chain;
  };
  const std::vector<Ancestor> from_source = ancestors(source);
  const std::vector<Ancestor> from_target = ancestors(target);
  // The first ancestor of `target` that is also one of `source` is the common one.
  for (const Ancestor& t : from_target) {
    for (const Ancestor& s : from_source) {
      if (*t.frame == *s.frame) return t.T_frame_start.inverse() * s.T_frame_start;
    }
  }
  return makeError(ErrorCode::kNotFound,
                   "frames " + quoted(target) + " and " + quoted(source) +
                       " are not connected: " + quoted(target) + " is in the tree of " +
                       quoted(*from_target.back().frame) + ", " + quoted(source) +
                       " in the tree of " + quoted(*from_source.back().frame));
}

std::vector<FrameEdge> FrameTree::edges() const {
  std::vector<FrameEdge> out;
  out.reserve(edges_.size());
  for (const bool is_static : {true, false}) {
    for (const FrameEdge& edge : edges_) {
      if (edge.is_static == is_static) out.push_back(edge);
    }
  }
  return out;
}

}  // namespace semmap
