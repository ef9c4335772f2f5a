#pragma once
// The mapping library's results in the API's wire forms (proto/): the one place where the
// server turns its own types into answers.

#include <vector>

#include "semmap/mapping/objects.h"
#include "semmap/mapping/session.h"
#include "semmap/proto/frame.h"
#include "semmap/proto/query.h"

namespace semmap::server {

proto::Object objectOf(const SemanticObject& o);
std::vector<proto::Object> objectsOf(const std::vector<SemanticObject>& objects);
/// The detections, fusion statistics and sensor pose of a fused frame; times and counters are
/// the caller's.
proto::FrameAnswer frameAnswerOf(const FrameResult& r, double stamp_s);

}  // namespace semmap::server
