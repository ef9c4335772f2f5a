// Semantic relocalization over HTTP: POST .../localize on a session mapped from the first half of
// the synthetic demo sequence finds frames of the second half without a prior, within the
// issue's 5 cm and 2 degrees, changes nothing, and refuses what it cannot answer.
#include <algorithm>
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test_util.h"

#include "server_fixture.h"

#include <httplib.h>
#include <nlohmann/json.hpp>

using namespace semmap;
using nlohmann::json;

namespace {

Eigen::Isometry3d poseOf(const json& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(t["translation"][0], t["translation"][1], t["translation"][2]);
  T.linear() =
      Eigen::Quaterniond(t["rotation"][3], t["rotation"][0], t["rotation"][1], t["rotation"][2])
          .normalized()
          .toRotationMatrix();
  return T;
}

// The frame's true base_footprint pose: its meta's map -> base_footprint edge.
Eigen::Isometry3d truthOf(const dataset::FrameMessage& m) {
  const json meta = json::parse(m.meta);
  for (const json& e : meta["transforms"]) {
    if (e["parent"] == "map") return poseOf(e);
  }
  ADD_FAILURE() << "the frame has no map edge";
  return Eigen::Isometry3d::Identity();
}

// A session made from `spec` and fed the first 4 frames; its path, or "" after a failure.
std::string mappedSession(httplib::Client& c, const std::string& spec,
                          const std::vector<dataset::FrameMessage>& frames) {
  auto r = c.Post("/v1/sessions", spec, "application/json");
  EXPECT_TRUE(r && r->status == 201);
  if (!r || r->status != 201) return "";
  const std::string path = "/v1/sessions/" + json::parse(r->body)["id"].get<std::string>();
  for (std::size_t i = 0; i < 4; ++i) {
    auto p = c.Post((path + "/frames").c_str(), test::frameForm(frames[i]));
    EXPECT_TRUE(p && p->status == 201);
    if (!p || p->status != 201) return "";
  }
  return path;
}

TEST(LocalizeRoute, FindsTheSecondHalfOfTheSequenceWithoutAPrior) {
  test::InProcessServer server;
  auto c = server.client();
  auto r = c.Post("/v1/sessions", R"({"name": "map"})", "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const std::string id = json::parse(r->body)["id"];
  const std::string path = "/v1/sessions/" + id;
  const auto frames = test::syntheticFrames();
  ASSERT_EQ(frames.size(), 12u);
  const std::size_t half = frames.size() / 2;
  for (std::size_t i = 0; i < half; ++i) {
    auto p = c.Post((path + "/frames").c_str(), test::frameForm(frames[i]));
    ASSERT_TRUE(p);
    ASSERT_EQ(p->status, 201) << p->body.substr(0, 300);
  }
  const std::string map_before = c.Get((path + "/map?format=json").c_str())->body;

  std::vector<double> errors_m, errors_deg;
  std::size_t accepted = 0;
  // Every other frame of the second half: on the sanitized build each call takes tens of
  // seconds.
  std::size_t tried = 0;
  for (std::size_t i = half; i < frames.size(); i += 2) {
    SCOPED_TRACE("frame " + std::to_string(i));
    ++tried;
    auto a = c.Post((path + "/localize").c_str(), test::frameForm(frames[i]));
    ASSERT_TRUE(a);
    if (a->status == 422) continue;  // too few objects in view: refused, and counted below
    ASSERT_EQ(a->status, 200) << a->body.substr(0, 400);
    const json answer = json::parse(a->body);
    EXPECT_EQ(answer["frame"], "base_footprint");
    EXPECT_TRUE(answer["planar"]);
    if (!answer["accepted"].get<bool>()) continue;
    ++accepted;
    ASSERT_FALSE(answer["hypotheses"].empty());
    const json& best = answer["hypotheses"][0];
    const Eigen::Isometry3d found = poseOf(best["pose"]);
    const Eigen::Isometry3d truth = truthOf(frames[i]);
    const double e_m = (found.translation() - truth.translation()).norm();
    const double e_deg =
        Eigen::AngleAxisd(found.linear().transpose() * truth.linear()).angle() * 180.0 / M_PI;
    // An accepted answer is never somewhere wrong.
    EXPECT_LT(e_m, 0.25) << best.dump();
    errors_m.push_back(e_m);
    errors_deg.push_back(e_deg);
    EXPECT_FALSE(best["matches"].empty());
    EXPECT_EQ(best["covariance"].size(), 36u);
  }
  // Most of the second half is found, and the median error is within the issue's bound.
  EXPECT_GE(accepted, (tried + 1) / 2);
  ASSERT_FALSE(errors_m.empty());
  std::sort(errors_m.begin(), errors_m.end());
  std::sort(errors_deg.begin(), errors_deg.end());
  EXPECT_LE(errors_m[errors_m.size() / 2], 0.05);
  EXPECT_LE(errors_deg[errors_deg.size() / 2], 2.0);
  std::cout << "  localized " << accepted << " of " << tried << " frames; median error "
            << errors_m[errors_m.size() / 2] * 100 << " cm, " << errors_deg[errors_deg.size() / 2]
            << " deg\n";

  // The map is not changed, and no frame was logged.
  EXPECT_EQ(c.Get((path + "/map?format=json").c_str())->body, map_before);
  EXPECT_EQ(json::parse(c.Get(path.c_str())->body)["frames"], half);
}

TEST(LocalizeRoute, RefusesWhatItCannotAnswer) {
  test::InProcessServer server;
  auto c = server.client();
  const auto frames = test::syntheticFrames();
  const std::string path = mappedSession(c, R"({"name": "map"})", frames);
  ASSERT_FALSE(path.empty());
  auto post = [&](const std::string& where, httplib::MultipartFormDataItems items) {
    auto a = c.Post(where.c_str(), items);
    EXPECT_TRUE(a);
    return a ? std::make_pair(a->status, json::parse(a->body, nullptr, false))
             : std::make_pair(-1, json());
  };
  // Nothing detected and no prior: 422 saying how many matched and how many are needed.
  json meta = json::parse(frames[5].meta);
  meta["instances"] = json::array();
  const std::string empty_meta = meta.dump();
  auto items = test::withPart(test::frameForm(frames[5]), "masks", nullptr);
  items = test::withPart(items, "meta", &empty_meta);
  auto [s1, few] = post(path + "/localize", items);
  EXPECT_EQ(s1, 422) << few.dump();
  EXPECT_NE(few["error"]["message"].get<std::string>().find("too few objects"), std::string::npos)
      << few.dump();
  // A prior whose covariance is not positive definite, or is not 36 numbers: 400.
  const Eigen::Isometry3d truth = truthOf(frames[5]);
  json covariance = json::array();
  for (int i = 0; i < 36; ++i) covariance.push_back(i % 7 == 0 ? -0.01 : 0.0);
  const Eigen::Quaterniond q(truth.linear());
  json prior = {{"pose",
                 {{"translation", {truth.translation().x(), truth.translation().y(), 0.0}},
                  {"rotation", {q.x(), q.y(), q.z(), q.w()}}}},
                {"covariance", covariance}};
  auto with_prior = [&](const json& p) {
    auto form = test::frameForm(frames[5]);
    form.push_back({"prior", p.dump(), "prior.json", "application/json"});
    return form;
  };
  auto [s2, bad] = post(path + "/localize", with_prior(prior));
  EXPECT_EQ(s2, 400) << bad.dump();
  json short_prior = prior;
  short_prior["covariance"] = json::array({0.01, 0.0});
  EXPECT_EQ(post(path + "/localize", with_prior(short_prior)).first, 400);
  EXPECT_EQ(post(path + "/localize", with_prior(json("not a prior"))).first, 400);
  // The same prior with a good covariance is answered near it.
  for (int i = 0; i < 36; ++i) prior["covariance"][i] = i % 7 == 0 ? 0.01 : 0.0;
  auto [s3, good] = post(path + "/localize", with_prior(prior));
  ASSERT_EQ(s3, 200) << good.dump();
  ASSERT_FALSE(good["hypotheses"].empty());
  EXPECT_LT((poseOf(good["hypotheses"][0]["pose"]).translation() - truth.translation()).norm(),
            0.1);
  // An unknown session: 404; not multipart: 415.
  EXPECT_EQ(post("/v1/sessions/ffffffffffff/localize", test::frameForm(frames[5])).first, 404);
  auto text = c.Post((path + "/localize").c_str(), "{}", "application/json");
  ASSERT_TRUE(text);
  EXPECT_EQ(text->status, 415);
}

// The frame's meta with "pose": "localize" in place of its pose: no transform from the map or
// odom frame (the server would not use them), the mounting kept; with `prior`, as
// localize_prior.
std::string localizeMeta(const dataset::FrameMessage& m, const json& prior) {
  json meta = json::parse(m.meta);
  json kept = json::array();
  for (const json& e : meta["transforms"]) {
    if (e["parent"] != "map" && e["parent"] != "odom") kept.push_back(e);
  }
  meta["transforms"] = kept;
  meta.erase("covariance");
  meta["pose"] = "localize";
  if (!prior.is_null()) meta["localize_prior"] = prior;
  return meta.dump();
}

// A prior off the truth by (dx, dy) metres and dyaw degrees, with sigmas of 0.1 m and about 6
// degrees on every axis.
json priorNear(const Eigen::Isometry3d& truth, double dx, double dy, double dyaw_deg) {
  Eigen::Isometry3d p = truth;
  p.translation() += Eigen::Vector3d(dx, dy, 0.0);
  p.linear() = Eigen::AngleAxisd(dyaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()) * p.linear();
  const Eigen::Quaterniond q(p.linear());
  json covariance = json::array();
  for (int i = 0; i < 36; ++i) covariance.push_back(i % 7 == 0 ? 0.01 : 0.0);
  return {{"pose",
           {{"translation", {p.translation().x(), p.translation().y(), p.translation().z()}},
            {"rotation", {q.x(), q.y(), q.z(), q.w()}}}},
          {"covariance", covariance}};
}

// semmap_localize_total{result="..."} from /metrics.
double localizeCount(httplib::Client& c, const std::string& result) {
  auto m = c.Get("/metrics");
  if (!m || m->status != 200) return -1.0;
  const std::string key = "semmap_localize_total{result=\"" + result + "\"} ";
  const std::size_t at = m->body.find(key);
  return at == std::string::npos ? 0.0 : std::stod(m->body.substr(at + key.size()));
}

TEST(LocalizeRoute, AFramePostedWithPoseLocalizeFusesAtTheFoundPoseOrChangesNothing) {
  test::InProcessServer server;
  auto c = server.client();
  // A localization holds the answer for tens of seconds on the sanitized build of a loaded
  // machine: more than the fixture's 60 s may pass.
  c.set_read_timeout(300, 0);
  const auto frames = test::syntheticFrames();
  const std::string path = mappedSession(c, R"({"name": "map", "keep_raw_frames": true})", frames);
  ASSERT_FALSE(path.empty());
  auto post = [&](const dataset::FrameMessage& m, const std::string& meta) {
    auto a = c.Post((path + "/frames").c_str(), test::withPart(test::frameForm(m), "meta", &meta));
    EXPECT_TRUE(a);
    return a ? std::make_pair(a->status, json::parse(a->body, nullptr, false))
             : std::make_pair(-1, json());
  };
  auto frameCount = [&] { return json::parse(c.Get(path.c_str())->body)["frames"].get<int>(); };
  const std::string map_before = c.Get((path + "/map?format=json").c_str())->body;

  // Bad requests: 400, nothing changes.
  json meta = json::parse(localizeMeta(frames[5], nullptr));
  meta["pose"] = "guess";
  EXPECT_EQ(post(frames[5], meta.dump()).first, 400);
  meta = json::parse(frames[5].meta);
  meta["localize_prior"] = priorNear(truthOf(frames[5]), 0.0, 0.0, 0.0);
  EXPECT_EQ(post(frames[5], meta.dump()).first, 400);

  // Refused: nothing detected, so too few objects: 422 with the localization's reason, no frame
  // logged, the map unchanged, and the stamp still free for the same frame with its pose.
  meta = json::parse(localizeMeta(frames[5], nullptr));
  meta["instances"] = json::array();
  auto empty = test::withPart(test::frameForm(frames[5]), "masks", nullptr);
  const std::string empty_meta = meta.dump();
  auto refused = c.Post((path + "/frames").c_str(), test::withPart(empty, "meta", &empty_meta));
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 422) << refused->body;
  EXPECT_NE(refused->body.find("too few objects"), std::string::npos) << refused->body;
  EXPECT_EQ(frameCount(), 4);
  EXPECT_EQ(c.Get((path + "/map?format=json").c_str())->body, map_before);
  // The refused frame's stamp was not taken: the frame with its own pose is fused.
  auto p = c.Post((path + "/frames").c_str(), test::frameForm(frames[5]));
  ASSERT_TRUE(p);
  EXPECT_EQ(p->status, 201) << p->body.substr(0, 300);
  EXPECT_EQ(frameCount(), 5);
  const std::string map_fused = c.Get((path + "/map?format=json").c_str())->body;

  // Fused: from a prior 15 cm and 4 degrees off, at the pose found, within 5 cm and 2 degrees
  // of the truth, with the covariance found as its uncertainty; the answer says where.
  const Eigen::Isometry3d truth = truthOf(frames[6]);
  auto [status, answer] = post(frames[6], localizeMeta(frames[6], priorNear(truth, 0.1, -0.11, 4)));
  ASSERT_EQ(status, 201) << answer.dump().substr(0, 600);
  ASSERT_TRUE(answer.contains("localized")) << answer.dump().substr(0, 600);
  const json& localized = answer["localized"];
  EXPECT_EQ(localized["frame"], "base_footprint");
  EXPECT_GE(localized["score"].get<double>(), 0.55);
  EXPECT_FALSE(localized["matches"].empty());
  const Eigen::Isometry3d found = poseOf(localized["pose"]);
  EXPECT_LT((found.translation() - truth.translation()).norm(), 0.05);
  EXPECT_LT(Eigen::AngleAxisd(found.linear().transpose() * truth.linear()).angle() * 180.0 / M_PI,
            2.0);
  EXPECT_GT(localized["covariance"][0].get<double>(), 0.0);
  EXPECT_EQ(frameCount(), 6);
  EXPECT_NE(c.Get((path + "/map?format=json").c_str())->body, map_fused);
  // The frame log holds the pose found as the robot's pose at that frame.
  const std::uint32_t sequence = answer["sequence"];
  auto record = c.Get((path + "/frames/" + std::to_string(sequence)).c_str());
  ASSERT_TRUE(record && record->status == 200);
  const Eigen::Isometry3d logged = poseOf(json::parse(record->body)["robot_pose"]);
  EXPECT_LT((logged.translation() - found.translation()).norm(), 1e-6);

  // Sent again (the client lost the answer): the repeat is refused before any localization.
  const double localized_before = localizeCount(c, "ok");
  EXPECT_EQ(localized_before, 1.0);
  auto [again, conflict] =
      post(frames[6], localizeMeta(frames[6], priorNear(truth, 0.1, -0.11, 4)));
  EXPECT_EQ(again, 409) << conflict.dump();
  EXPECT_EQ(localizeCount(c, "ok"), localized_before);
  EXPECT_EQ(frameCount(), 6);

  // A replay fuses the frame where it was fused (its kept meta holds the pose found), without
  // localizing it again: the same map.
  auto replay = c.Post((path + "/replay").c_str(), R"({"name": "again"})", "application/json");
  ASSERT_TRUE(replay);
  ASSERT_EQ(replay->status, 201) << replay->body;
  const json replayed = json::parse(replay->body);
  EXPECT_EQ(replayed["replayed_frames"], 6);
  EXPECT_EQ(localizeCount(c, "ok"), localized_before);
  const std::string other = "/v1/sessions/" + replayed["id"].get<std::string>();
  EXPECT_EQ(c.Get((other + "/map?format=json").c_str())->body,
            c.Get((path + "/map?format=json").c_str())->body);
}

}  // namespace
