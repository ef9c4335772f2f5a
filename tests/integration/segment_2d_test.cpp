// The server's own 2D segmentation and box-only instances, over HTTP: a frame without instances
// to a session with a segmenter is segmented by its model (a real ONNX file, written at the start
// of the run by tests/models/make_test_models.py); models that cannot serve stop the server at
// start; sessions name segmenters the server has, or get a 400.
#include <cstdlib>
#include <iostream>

#include "config.h"
#include "segment_2d_util.h"

using namespace semmap;
using nlohmann::json;

namespace {

using test::modelsDir;
using test::paintedFrame;
using test::paintModel;
using test::withPaintModel;

json postJson(httplib::Client& c, const std::string& path, const json& body, int& status) {
  auto r = c.Post(path.c_str(), body.dump(), "application/json");
  status = r ? r->status : -1;
  return r ? json::parse(r->body, nullptr, false) : json();
}

json postForm(httplib::Client& c, const std::string& path,
              const httplib::MultipartFormDataItems& form, int& status) {
  auto r = c.Post(path.c_str(), form);
  status = r ? r->status : -1;
  return r ? json::parse(r->body, nullptr, false) : json();
}

}  // namespace

TEST(Segment2d, AFrameWithoutInstancesIsSegmentedByTheSessionsModel) {
  test::InProcessServer server({}, withPaintModel());
  auto c = server.client();
  int status = 0;
  const json created =
      postJson(c, "/v1/sessions", {{"name", "camera-only"}, {"segmenter_2d", "paint"}}, status);
  ASSERT_EQ(status, 201) << created.dump();
  EXPECT_EQ(created["spec"]["segmenter_2d"], "paint");
  const std::string frames = "/v1/sessions/" + created["id"].get<std::string>() + "/frames";
  const auto messages = test::syntheticFrames();
  ASSERT_GE(messages.size(), 3u);

  std::size_t painted = 0;
  const dataset::FrameMessage bare = paintedFrame(messages[0], &painted);
  ASSERT_GT(painted, 500u);
  json answer = postForm(c, frames, test::frameForm(bare), status);
  ASSERT_EQ(status, 201) << answer.dump();
  ASSERT_TRUE(answer["times_ms"].contains("segment_2d")) << answer["times_ms"].dump();
  EXPECT_GE(answer["times_ms"]["segment_2d"].get<double>(), 0.0);
  ASSERT_EQ(answer["segmented_2d"]["segmenter"], "paint");
  const json found = answer["segmented_2d"]["instances"];
  ASSERT_GE(found.size(), 1u) << answer.dump();
  EXPECT_EQ(found[0]["class"], "cup");
  EXPECT_EQ(found[0]["id"], 1);
  // The painted region may come apart into a few components; together they are all of it.
  std::size_t found_pixels = 0;
  for (const json& i : found) found_pixels += i["pixels"].get<std::size_t>();
  EXPECT_EQ(found_pixels, painted);
  ASSERT_FALSE(answer["detections"].empty());
  const json& d = answer["detections"][0];
  EXPECT_EQ(d["class"], "cup");
  EXPECT_EQ(d["instance"], 1);
  EXPECT_FALSE(d.contains("dropped")) << d.dump();
  EXPECT_GT(d["points"].get<int>(), 100);

  // A frame that brings its own instances skips the model.
  answer = postForm(c, frames, test::frameForm(messages[1]), status);
  ASSERT_EQ(status, 201) << answer.dump();
  EXPECT_FALSE(answer["times_ms"].contains("segment_2d"));
  EXPECT_FALSE(answer.contains("segmented_2d"));
  EXPECT_GT(answer["detections"].size(), 1u);
  bool scene_class = false;
  for (const json& det : answer["detections"]) scene_class = scene_class || det["class"] != "cup";
  EXPECT_TRUE(scene_class) << "the frame's own classes are used";

  // So does one that says its segmenter found nothing.
  dataset::FrameMessage nothing = paintedFrame(messages[2]);
  json meta = json::parse(nothing.meta);
  meta["instances"] = json::array();
  nothing.meta = meta.dump();
  answer = postForm(c, frames, test::frameForm(nothing), status);
  ASSERT_EQ(status, 201) << answer.dump();
  EXPECT_TRUE(answer["detections"].empty());
  EXPECT_FALSE(answer["times_ms"].contains("segment_2d"));

  // Without a colour image there is nothing to segment: a 400 that says so.
  const auto no_colour =
      test::withPart(test::frameForm(paintedFrame(messages[2])), "color", nullptr);
  answer = postForm(c, frames, no_colour, status);
  EXPECT_EQ(status, 400);
  EXPECT_NE(answer["error"]["message"].get<std::string>().find("color"), std::string::npos);

  // The stage is in /metrics, with the instances it found.
  auto metrics = c.Get("/metrics");
  ASSERT_TRUE(metrics);
  EXPECT_NE(metrics->body.find("semmap_frame_stage_seconds_count{stage=\"segment_2d\"} 1"),
            std::string::npos);
  EXPECT_NE(metrics->body.find("semmap_segment_2d_instances_total{segmenter=\"paint\"} " +
                               std::to_string(found.size())),
            std::string::npos)
      << metrics->body.substr(0, 2000);

  // The frame log keeps the answer; a session without a segmenter maps such a frame to nothing.
  const json plain = postJson(c, "/v1/sessions", {{"name", "plain"}}, status);
  ASSERT_EQ(status, 201);
  answer = postForm(c, "/v1/sessions/" + plain["id"].get<std::string>() + "/frames",
                    test::frameForm(bare), status);
  ASSERT_EQ(status, 201) << answer.dump();
  EXPECT_TRUE(answer["detections"].empty());
  EXPECT_FALSE(answer.contains("segmented_2d"));
}

TEST(Segment2d, ASessionNamesASegmenterTheServerHasOrGetsA400) {
  test::InProcessServer with({}, withPaintModel());
  auto c = with.client();
  int status = 0;
  json r = postJson(c, "/v1/sessions", {{"name", "a"}, {"segmenter_2d", "yolo"}}, status);
  EXPECT_EQ(status, 400);
  EXPECT_NE(r["error"]["message"].get<std::string>().find("known: paint"), std::string::npos)
      << r.dump();
  r = postJson(c, "/v1/sessions", {{"name", "a"}, {"segmenter_2d", ""}}, status);
  EXPECT_EQ(status, 400);
  r = postJson(c, "/v1/sessions", {{"name", "a"}, {"segmenter_2d", nullptr}}, status);
  EXPECT_EQ(status, 201) << r.dump();
  EXPECT_TRUE(r["spec"]["segmenter_2d"].is_null());

  test::InProcessServer without;
  auto c2 = without.client();
  r = postJson(c2, "/v1/sessions", {{"name", "b"}, {"segmenter_2d", "paint"}}, status);
  EXPECT_EQ(status, 400);
  EXPECT_NE(r["error"]["message"].get<std::string>().find("it has none"), std::string::npos)
      << r.dump();
  auto list = c2.Get("/v1/sessions");
  ASSERT_TRUE(list);
  EXPECT_TRUE(json::parse(list->body)["sessions"].empty());
}

TEST(Segment2d, ModelsThatCannotServeStopTheServiceAtStart) {
  const auto dir = test::uniqueTempDir("semmap-bad-models");
  struct Case {
    std::string what;
    OnnxSegmenterOptions options;
    std::string message;
  };
  OnnxSegmenterOptions missing = paintModel();
  missing.model_path = (dir / "absent.onnx").string();
  OnnxSegmenterOptions garbage = paintModel();
  garbage.model_path = (modelsDir() / "garbage.onnx").string();
  OnnxSegmenterOptions misfit = paintModel();
  misfit.layout = OnnxLayout::kYoloSeg;
  OnnxSegmenterOptions classes = paintModel();
  classes.classes.push_back("chair");
  for (const Case& k :
       std::vector<Case>{{"missing", missing, "no such file"},
                         {"unreadable", garbage, "cannot read it as an ONNX model"},
                         {"outputs of another layout", misfit, "needs two outputs"},
                         {"another class count", classes, "the configuration names 4"}}) {
    server::ServiceOptions o;
    o.data_dir = (dir / "data").string();
    o.segmenters_2d["paint"] = k.options;
    auto s = server::Service::open(o);
    ASSERT_FALSE(s.ok()) << k.what;
    EXPECT_NE(s.error().message.find("2D segmenter \"paint\""), std::string::npos)
        << s.error().message;
    EXPECT_NE(s.error().message.find(k.message), std::string::npos) << s.error().message;
  }

  // The real semmapd, given such a configuration file, exits at once with the reason.
  const json config = {
      {"segmenters",
       {{"yolo", {{"model", "absent.onnx"}, {"layout", "yolov8-seg"}, {"classes", {"cup"}}}}}}};
  std::ofstream(dir / "semmapd.json") << config.dump();
  const std::string log = (dir / "semmapd.log").string();
  const std::string cmd = std::string(SEMMAPD_PATH) + " --config " +
                          (dir / "semmapd.json").string() + " --port 0 --data-dir " +
                          (dir / "db").string() + " > " + log + " 2>&1";
  const int rc = std::system(cmd.c_str());
  EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 1) << rc;
  std::ifstream in(log);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // The relative model path was taken from the configuration file's folder.
  EXPECT_NE(text.find((dir / "absent.onnx").string() + ": no such file"), std::string::npos)
      << text;
  std::filesystem::remove_all(dir);
}

TEST(Segment2d, TheConfigurationFileDefinesSegmenters) {
  const auto dir = test::uniqueTempDir("semmap-config-models");
  auto parse = [&](const json& config, std::string& error) {
    std::ofstream(dir / "c.json") << config.dump();
    bool help = false;
    auto c =
        server::parseConfig({"--config", (dir / "c.json").string(), "--dnn-threads", "2"}, help);
    error = c.ok() ? "" : c.error().message;
    return c;
  };
  std::string error;
  auto ok = parse({{"segmenters",
                    {{"seg",
                      {{"model", "models/y.onnx"},
                       {"layout", "semantic"},
                       {"classes", {"Background", "Dining Table"}},
                       {"input_width", 512},
                       {"input_height", 384},
                       {"min_area_px", 50},
                       {"mean", {0.485, 0.456, 0.406}},
                       {"std", {0.229, 0.224, 0.225}}}}}}},
                  error);
  ASSERT_TRUE(ok.ok()) << error;
  const OnnxSegmenterOptions& o = ok->service.segmenters_2d.at("seg");
  EXPECT_EQ(o.model_path, (dir / "models" / "y.onnx").string());
  EXPECT_EQ(o.layout, OnnxLayout::kSemantic);
  EXPECT_EQ(o.classes, (std::vector<std::string>{"background", "dining table"}));
  EXPECT_EQ(o.input_width, 512);
  EXPECT_EQ(o.input_height, 384);
  EXPECT_EQ(o.min_area_px, 50);
  EXPECT_FLOAT_EQ(o.stddev[2], 0.225f);
  EXPECT_EQ(ok->service.dnn_threads, 2);

  for (const json& bad : std::vector<json>{
           {{"segmenters", {{"s", {{"model", "y.onnx"}}}}}},  // no classes
           {{"segmenters", {{"s", {{"model", "y.onnx"}, {"classes", {"a"}}, {"size", 3}}}}}},
           {{"segmenters", {{"s", {{"model", "y.onnx"}, {"classes", {"a"}}, {"layout", "ssd"}}}}}},
           {{"segmenters",
             {{"s", {{"model", "y.onnx"}, {"classes", {"a"}}, {"score_threshold", 2}}}}}},
           {{"segmenters", {{"s", {{"model", "y.onnx"}, {"classes", {"a"}}, {"mean", {0, 0}}}}}}},
           {{"segmenters", {{"bad name", {{"model", "y.onnx"}, {"classes", {"a"}}}}}}},
           {{"segmenters", {1, 2}}},
       }) {
    EXPECT_FALSE(parse(bad, error).ok()) << bad.dump();
    EXPECT_NE(error.find("c.json"), std::string::npos) << error;
  }
  bool help = false;
  EXPECT_FALSE(server::parseConfig({"--dnn-threads", "-1"}, help).ok());
  std::filesystem::remove_all(dir);
}

TEST(Segment2d, SessionsKeepTheirSegmenterAcrossARestart) {
  const auto dir = test::uniqueTempDir("semmap-restart-models");
  server::ServiceOptions o = withPaintModel();
  o.data_dir = (dir / "data").string();
  std::string id;
  {
    auto s = server::Service::open(o);
    ASSERT_TRUE(s.ok()) << s.error().message;
    proto::SessionSpec spec;
    ASSERT_TRUE(proto::fromJson({{"name", "camera"}, {"segmenter_2d", "paint"}}, spec).ok());
    auto created = (*s)->createSession(spec);
    ASSERT_TRUE(created.ok()) << created.error().message;
    id = created->id;
  }
  {
    auto s = server::Service::open(o);
    ASSERT_TRUE(s.ok()) << s.error().message;
    auto details = (*s)->session(id);
    ASSERT_TRUE(details.ok());
    EXPECT_EQ(details->spec.segmenter_2d, "paint");
    const dataset::FrameMessage bare = paintedFrame(test::syntheticFrames()[0]);
    server::FrameParts parts{bare.meta, bare.colour, bare.depth, "", ""};
    auto answer = (*s)->postFrame(id, parts);
    ASSERT_TRUE(answer.ok()) << answer.error().message;
    ASSERT_FALSE(answer->detections.empty());
    EXPECT_EQ(answer->detections[0].class_name, "cup");
  }
  // A configuration without the session's segmenter cannot serve the session: it says which.
  server::ServiceOptions without;
  without.data_dir = o.data_dir;
  auto s = server::Service::open(without);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find(id), std::string::npos) << s.error().message;
  EXPECT_NE(s.error().message.find("\"paint\""), std::string::npos) << s.error().message;
  std::filesystem::remove_all(dir);
}

// Box-only instances: the boxes of the synthetic frame's masks, posted without the masks.
TEST(BoxOnly, SyntheticBoxesGiveDetectionsAsTheirMasksDo) {
  test::InProcessServer server;
  auto c = server.client();
  int status = 0;
  const json masks_session = postJson(c, "/v1/sessions", {{"name", "masks"}}, status);
  ASSERT_EQ(status, 201);
  const json boxes_session = postJson(c, "/v1/sessions", {{"name", "boxes"}}, status);
  ASSERT_EQ(status, 201);
  const dataset::FrameMessage m = test::syntheticFrames()[0];
  json meta = json::parse(m.meta);
  const int w = meta["intrinsics"]["width"];
  const int h = meta["intrinsics"]["height"];
  auto mask = decodeInstanceMask(m.masks, *parseInstanceList(meta["instances"].dump()), w, h);
  ASSERT_TRUE(mask.ok());
  std::size_t with_pixels = 0;
  for (const Detection2D& d : splitDetections(*mask)) {
    for (json& i : meta["instances"]) {
      if (i["id"] != d.instance.id) continue;
      if (d.pixels.empty()) {
        i["box"] = {0, 0, 1, 1};
        continue;
      }
      ++with_pixels;
      i["box"] = {d.box.u_min, d.box.v_min, d.box.u_max - d.box.u_min + 1,
                  d.box.v_max - d.box.v_min + 1};
    }
  }
  dataset::FrameMessage boxed = m;
  boxed.masks.clear();
  boxed.meta = meta.dump();
  const json by_mask =
      postForm(c, "/v1/sessions/" + masks_session["id"].get<std::string>() + "/frames",
               test::frameForm(m), status);
  ASSERT_EQ(status, 201) << by_mask.dump();
  const json by_box =
      postForm(c, "/v1/sessions/" + boxes_session["id"].get<std::string>() + "/frames",
               test::frameForm(boxed), status);
  ASSERT_EQ(status, 201) << by_box.dump();
  ASSERT_EQ(by_box["detections"].size(), by_mask["detections"].size());
  std::size_t kept = 0;
  std::vector<std::string> near, far;
  for (std::size_t k = 0; k < by_box["detections"].size(); ++k) {
    const json& b = by_box["detections"][k];
    const json& mk = by_mask["detections"][k];
    EXPECT_EQ(b["class"], mk["class"]);
    if (b.contains("dropped") || mk.contains("dropped")) continue;
    ++kept;
    Eigen::Vector3d cb, cm;
    for (int a = 0; a < 3; ++a) {
      cb[a] = b["sensor"]["centroid"][a];
      cm[a] = mk["sensor"]["centroid"][a];
    }
    // The object grown from the box's centre is the one the mask shows.
    ((cb - cm).norm() < 0.10 ? near : far).push_back(b["class"]);
  }
  EXPECT_GE(kept + 1, with_pixels);
  // Measured: 7 of the 10 kept. The centre third of the box misses the chair (thin legs and
  // back, the wall seen through them fills the box) and the picture frame (the wall behind it),
  // and the suitcase, half hidden behind another object: the limitation of a seed from the
  // box's centre that the paper names in its section 5. A mask has none of it.
  EXPECT_GE(near.size() + 3, kept);
  for (const std::string& cls : far) {
    EXPECT_TRUE(cls == "chair" || cls == "picture frame" || cls == "suitcase")
        << cls << " was not grown from its box";
  }
}

// The recorded cabinet through the server with the YOLO boxes alone: one cabinet in the map,
// where the masks put it.
TEST(BoxOnly, TheRecordedCabinetFromYoloBoxesAloneIsOneCabinet) {
  SKIP_WITHOUT_CABINET();
  auto seq = dataset::openSequence(test::cabinetDir());
  ASSERT_TRUE(seq.ok()) << seq.error().message;
  ASSERT_FALSE(seq->gt_boxes.empty());
  test::InProcessServer server;
  auto c = server.client();
  int status = 0;
  const json created = postJson(c, "/v1/sessions", {{"name", "yolo-boxes"}}, status);
  ASSERT_EQ(status, 201);
  const std::string frames = "/v1/sessions/" + created["id"].get<std::string>() + "/frames";
  std::size_t posted = 0, kept = 0;
  for (std::size_t i = 0; i < seq->frames.size(); ++i) {
    auto m = dataset::frameMessage(*seq, i, {}, 1.0 / 30.0);
    if (!m.ok()) continue;
    auto boxes =
        dataset::readFrameBoxes(test::cabinetDir() + "/bbox_2d_yolov2", seq->frames[i].index);
    ASSERT_TRUE(boxes.ok()) << boxes.error().message;
    json meta = json::parse(m->meta);
    meta["instances"] = json::array();
    for (std::size_t k = 0; k < boxes->size(); ++k) {
      const dataset::BoxDetection& b = (*boxes)[k];
      meta["instances"].push_back({{"id", k + 1},
                                   {"class", "cabinet"},
                                   {"score", b.score},
                                   {"box", {b.x, b.y, b.width, b.height}}});
    }
    m->meta = meta.dump();
    m->masks.clear();
    const json answer = postForm(c, frames, test::frameForm(*m), status);
    ASSERT_EQ(status, 201) << answer.dump();
    ++posted;
    for (const json& d : answer["detections"]) kept += d.contains("dropped") ? 0 : 1;
  }
  EXPECT_EQ(posted, 58u);
  EXPECT_EQ(kept, 58u);  // one box per frame, each grown into a detection
  auto r = c.Get(("/v1/sessions/" + created["id"].get<std::string>() + "/objects").c_str());
  ASSERT_TRUE(r);
  const json objects = json::parse(r->body);
  ASSERT_EQ(objects["objects"].size(), 1u) << objects.dump();
  const json& cabinet = objects["objects"][0];
  EXPECT_EQ(cabinet["class"], "cabinet");
  const Eigen::Vector3d gt = seq->gt_boxes.front().centre_W;
  Eigen::Vector3d centre;
  for (int k = 0; k < 3; ++k) {
    centre[k] =
        0.5 * (cabinet["box"]["min"][k].get<double>() + cabinet["box"]["max"][k].get<double>());
  }
  std::cout << "cabinet from YOLO boxes: box centre " << (centre - gt).norm() * 100.0
            << " cm from the true one\n";
  EXPECT_LT((centre - gt).norm(), 0.10) << cabinet.dump();
}
