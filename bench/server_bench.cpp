// semmap_bench_server: the service end to end over HTTP on loopback, side by side with the same
// frames through the pipeline in process (no HTTP, no store).
//
//  1. ingest: frames/s from one client posting 640x480 frames (PNG decoding, 3D segmentation,
//     fusion with N = 10, objects, the store's commit), against decode + MappingSession::ingest
//     in process; the commit's latency (the answers' times_ms.store); then four sessions fed
//     by four clients at once, the same frames each: the aggregate rate against one client's;
//  2. nearest: latency of GET /nearest at a fixed request rate, alone and while another client
//     ingests as fast as it can.
// On SQLite, and with --store postgresql://... on PostgreSQL too, in the same run, side by side.
//
//   semmap_bench_server [--frames 120] [--rate 200] [--queries 2000] [--sync full|normal]
//                       [--data synthetic|cabinet] [--nice 10] [--store postgresql://...]
//                       [--json]
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <unistd.h>

#include "bench_data.h"

// Eigen first: httplib.h pulls in <resolv.h>, whose `_res` macro breaks Eigen's headers.
#include "app/frame_decoder.h"
#include "app/service.h"
#include "http/server.h"
#include "semmap/dataset/frame_message.h"
#include "semmap/sim/scene.h"

#include <httplib.h>
#include <nlohmann/json.hpp>

using namespace semmap;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

struct Stats {
  double p50 = 0, p99 = 0, max = 0, mean = 0;
  std::size_t over_2ms = 0;  // the bar for nearest queries
};

Stats stats(std::vector<double> v) {
  Stats s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto at = [&](double q) {
    return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
  };
  s.p50 = at(0.5);
  s.p99 = at(0.99);
  s.max = v.back();
  for (double x : v) {
    s.mean += x;
    s.over_2ms += x > 2.0 ? 1 : 0;
  }
  s.mean /= static_cast<double>(v.size());
  return s;
}

httplib::MultipartFormDataItems form(const dataset::FrameMessage& m, std::size_t n) {
  json meta = json::parse(m.meta);
  meta["stamp"] = 0.1 * static_cast<double>(n);
  httplib::MultipartFormDataItems items = {{"meta", meta.dump(), "", "application/json"},
                                           {"color", m.colour, "color.png", "image/png"},
                                           {"depth", m.depth, "depth.png", "image/png"}};
  if (!m.masks.empty()) items.push_back({"masks", m.masks, "masks.png", "image/png"});
  return items;
}

std::unique_ptr<httplib::Client> client(int port) {
  auto c = std::make_unique<httplib::Client>("127.0.0.1", port);
  c->set_tcp_nodelay(true);
  c->set_keep_alive(true);
  c->set_read_timeout(60, 0);
  return c;
}

std::string createSession(httplib::Client& c, const std::string& name) {
  auto r = c.Post("/v1/sessions", json{{"name", name}}.dump(), "application/json");
  if (!r || r->status != 201) {
    std::cerr << "cannot create a session: " << (r ? r->body : "no answer") << "\n";
    std::exit(1);
  }
  return json::parse(r->body)["id"];
}

}  // namespace

int main(int argc, char** argv) {
  int total_frames = 120;
  int rate = 200;
  int queries = 2000;
  std::string sync = "full";
  std::string data = "synthetic";
  bool as_json = false;
  int nice = server::ServiceOptions{}.frame_nice;
  std::string pg_store;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has = i + 1 < argc;
    if (a == "--frames" && has) {
      total_frames = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--rate" && has) {
      rate = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--queries" && has) {
      queries = std::max(10, std::atoi(argv[++i]));
    } else if (a == "--sync" && has) {
      sync = argv[++i];
    } else if (a == "--data" && has) {
      data = argv[++i];
    } else if (a == "--nice" && has) {
      nice = std::atoi(argv[++i]);
    } else if (a == "--store" && has) {
      pg_store = argv[++i];
    } else if (a == "--json") {
      as_json = true;
    } else {
      std::cerr << "usage: semmap_bench_server [--frames 120] [--rate 200] [--queries 2000] "
                   "[--sync full|normal] [--data synthetic|cabinet] [--nice 10] "
                   "[--store postgresql://...] [--json]\n";
      return 2;
    }
  }

  // The frames: the synthetic demo scene at 640x480 (10 objects), or the recorded cabinet.
  const std::string tmp = "/tmp/semmap-bench-server-" + std::to_string(::getpid());
  std::string seq_dir = tmp + "/seq";
  if (data == "cabinet") {
    seq_dir = bench::cabinetDir();
    if (seq_dir.empty()) {
      std::cerr << "the cabinet data is not there (set SEMMAP_CABINET_DIR)\n";
      return 1;
    }
  } else {
    const auto w = sim::writeSequence(seq_dir, sim::demoScene(), sim::demoTrajectory(24),
                                      sim::RenderOptions{}, sim::MaskDegradation{}, 3);
    if (!w.ok()) {
      std::cerr << w.error().message << "\n";
      return 1;
    }
  }
  auto seq = dataset::openSequence(seq_dir);
  if (!seq.ok()) {
    std::cerr << seq.error().message << "\n";
    return 1;
  }
  std::vector<dataset::FrameMessage> frames;
  for (std::size_t i = 0; i < seq->frames.size(); ++i) {
    auto m = dataset::frameMessage(*seq, i);
    if (m.ok()) frames.push_back(*m);
  }
  if (frames.empty()) {
    std::cerr << "no frame of " << seq_dir << " has a pose\n";
    return 1;
  }
  std::size_t detections = 0;
  for (const auto& f : frames) detections += json::parse(f.meta)["instances"].size();
  const json intrinsics = json::parse(frames.front().meta)["intrinsics"];
  const int width = intrinsics["width"];
  const int height = intrinsics["height"];

  // Baseline: the same frames decoded (as the service does for a session that keeps no raw
  // frames) and ingested in process.
  double inprocess_fps = 0.0;
  {
    auto session = MappingSession::create(SessionConfig{});
    server::FrameLimits limits;
    limits.temp_dir = "/tmp";
    const auto start = Clock::now();
    for (int n = 0; n < total_frames; ++n) {
      const auto& m = frames[static_cast<std::size_t>(n) % frames.size()];
      json meta = json::parse(m.meta);
      meta["stamp"] = 0.1 * n;
      auto in = server::decodeFrame({meta.dump(), m.colour, m.depth, "", m.masks}, limits,
                                    server::ColourDecode::kWhenSegmenting);
      if (!in.ok() || !(*session)->ingest(in->input).ok()) {
        std::cerr << "in-process ingest failed\n";
        return 1;
      }
    }
    inprocess_fps = total_frames / seconds(Clock::now() - start);
  }

  // The decode stage alone, in process: the colour decoded (a session that keeps raw frames)
  // against checked from its PNG header only (frames bringing their instances), interleaved.
  double decode_full_ms = 0.0;
  double decode_header_ms = 0.0;
  {
    server::FrameLimits limits;
    limits.temp_dir = "/tmp";
    for (int n = 0; n < total_frames; ++n) {
      const auto& m = frames[static_cast<std::size_t>(n) % frames.size()];
      const proto::FrameParts parts{m.meta, m.colour, m.depth, "", m.masks};
      for (const auto mode :
           {server::ColourDecode::kAlways, server::ColourDecode::kWhenSegmenting}) {
        const auto t0 = Clock::now();
        auto in = server::decodeFrame(parts, limits, mode);
        const double ms = 1000.0 * seconds(Clock::now() - t0);
        if (!in.ok()) {
          std::cerr << "in-process decode failed: " << in.error().message << "\n";
          return 1;
        }
        (mode == server::ColourDecode::kAlways ? decode_full_ms : decode_header_ms) +=
            ms / total_frames;
      }
    }
  }

  // The service on loopback, as semmapd runs it, on one store ("" is SQLite in tmp/db).
  auto measure = [&](const std::string& store) -> json {
    server::ServiceOptions options;
    options.data_dir = tmp + "/db";
    options.store = store;
    options.sync = sync == "normal" ? server::SyncMode::kNormal : server::SyncMode::kFull;
    options.frame_nice = nice;
    auto service = server::Service::open(options);
    if (!service.ok()) {
      std::cerr << service.error().message << "\n";
      std::exit(1);
    }
    httplib::Server http;
    server::HttpOptions http_options;
    http_options.log_requests = false;
    server::registerRoutes(http, **service, http_options);
    const int port = http.bind_to_any_port("127.0.0.1");
    std::thread listener([&] { http.listen_after_bind(); });
    while (!http.is_running()) std::this_thread::yield();

    // 1. One client, frames back to back.
    double http_fps = 0.0;
    Stats frame_ms;
    Stats commit_ms;
    std::map<std::string, double> stage_ms;  // mean of the answers' times_ms
    // Names of their own, so that a database used before takes the run; removed afterwards.
    const std::string suffix = "-" + std::to_string(::getpid());
    std::vector<std::string> created;
    {
      auto c = client(port);
      const std::string id = createSession(*c, "ingest" + suffix);
      created.push_back(id);
      std::vector<double> latencies;
      std::vector<double> commits;
      const auto start = Clock::now();
      for (int n = 0; n < total_frames; ++n) {
        const auto t0 = Clock::now();
        auto r = c->Post(("/v1/sessions/" + id + "/frames").c_str(),
                         form(frames[static_cast<std::size_t>(n) % frames.size()], n));
        if (!r || r->status != 201) {
          std::cerr << "frame failed: " << (r ? r->body : "no answer") << "\n";
          std::exit(1);
        }
        latencies.push_back(1000.0 * seconds(Clock::now() - t0));
        const json answer = json::parse(r->body);
        for (const auto& [stage, ms] : answer["times_ms"].items()) {
          stage_ms[stage] += ms.get<double>() / total_frames;
        }
        commits.push_back(answer["times_ms"].value("store", 0.0));
      }
      http_fps = total_frames / seconds(Clock::now() - start);
      frame_ms = stats(latencies);
      commit_ms = stats(commits);
    }

    // 1b. Four sessions, each fed by its own client at once, the same frames each: the
    //     aggregate rate against the one client's above.
    constexpr int kSessions = 4;
    double four_fps = 0.0;
    Stats four_frame_ms;
    {
      std::vector<std::string> ids;
      {
        auto c = client(port);
        for (int s = 0; s < kSessions; ++s) {
          ids.push_back(createSession(*c, "four-" + std::to_string(s) + suffix));
          created.push_back(ids.back());
        }
      }
      std::vector<std::vector<double>> latencies(kSessions);
      std::atomic<int> failed{0};
      std::vector<std::thread> clients;
      const auto start = Clock::now();
      for (int s = 0; s < kSessions; ++s) {
        clients.emplace_back([&, s] {
          auto c = client(port);
          for (int n = 0; n < total_frames; ++n) {
            const auto t0 = Clock::now();
            auto r =
                c->Post(("/v1/sessions/" + ids[static_cast<std::size_t>(s)] + "/frames").c_str(),
                        form(frames[static_cast<std::size_t>(n) % frames.size()], n));
            if (!r || r->status != 201) {
              ++failed;
              return;
            }
            latencies[static_cast<std::size_t>(s)].push_back(1000.0 * seconds(Clock::now() - t0));
          }
        });
      }
      for (std::thread& t : clients) t.join();
      if (failed > 0) {
        std::cerr << "a frame of the four sessions failed\n";
        std::exit(1);
      }
      four_fps = kSessions * total_frames / seconds(Clock::now() - start);
      std::vector<double> all;
      for (const auto& l : latencies) all.insert(all.end(), l.begin(), l.end());
      four_frame_ms = stats(all);
    }

    // 2. Nearest at a fixed rate, alone, then while another client ingests.
    auto nearest = [&](const std::string& id, bool with_ingest, std::size_t& ingested) {
      std::atomic<bool> stop{false};
      std::atomic<std::size_t> posted{0};
      std::thread ingester;
      if (with_ingest) {
        ingester = std::thread([&] {
          auto c = client(port);
          for (std::size_t n = 1000; !stop; ++n) {
            auto r = c->Post(("/v1/sessions/" + id + "/frames").c_str(),
                             form(frames[n % frames.size()], n));
            if (r && r->status == 201) ++posted;
          }
        });
      }
      auto c = client(port);
      const std::string cls = data == "cabinet" ? "cabinet" : "bottle";
      const std::string path = "/v1/sessions/" + id + "/nearest?class=" + cls + "&from=0,0,0";
      std::vector<double> latencies;
      const auto period = std::chrono::duration<double>(1.0 / rate);
      const auto start = Clock::now();
      for (int q = 0; q < queries; ++q) {
        std::this_thread::sleep_until(start +
                                      std::chrono::duration_cast<Clock::duration>(period * q));
        const auto t0 = Clock::now();
        auto r = c->Get(path.c_str());
        if (!r || r->status != 200) {
          std::cerr << "nearest failed: " << (r ? r->body : "no answer") << "\n";
          std::exit(1);
        }
        latencies.push_back(1000.0 * seconds(Clock::now() - t0));
      }
      stop = true;
      if (ingester.joinable()) ingester.join();
      ingested = posted;
      return stats(latencies);
    };
    std::string nearest_id;
    {
      auto c = client(port);
      nearest_id = createSession(*c, "nearest" + suffix);
      created.push_back(nearest_id);
      for (std::size_t n = 0; n < frames.size(); ++n) {
        c->Post(("/v1/sessions/" + nearest_id + "/frames").c_str(), form(frames[n], n));
      }
    }
    std::size_t unused = 0;
    std::size_t ingested = 0;
    const Stats alone = nearest(nearest_id, false, unused);
    const Stats loaded = nearest(nearest_id, true, ingested);
    const double loaded_s = static_cast<double>(queries) / rate;

    {
      auto c = client(port);
      for (const std::string& id : created) c->Delete(("/v1/sessions/" + id).c_str());
    }
    (*service)->stop();
    http.stop();
    listener.join();
    service->reset();
    return json{
        {"store", store.empty() ? "sqlite" : "postgresql"},
        {"ingest",
         {{"frames", total_frames},
          {"http_frames_per_s", http_fps},
          {"in_process_frames_per_s", inprocess_fps},
          {"http_over_in_process", http_fps / inprocess_fps},
          {"frame_ms", {{"p50", frame_ms.p50}, {"p99", frame_ms.p99}, {"max", frame_ms.max}}},
          {"commit_ms", {{"p50", commit_ms.p50}, {"p99", commit_ms.p99}, {"max", commit_ms.max}}},
          {"server_stage_mean_ms", stage_ms}}},
        {"four_sessions",
         {{"clients", kSessions},
          {"frames_each", total_frames},
          {"aggregate_frames_per_s", four_fps},
          {"over_one_client", four_fps / http_fps},
          {"frame_ms",
           {{"p50", four_frame_ms.p50}, {"p99", four_frame_ms.p99}, {"max", four_frame_ms.max}}}}},
        {"nearest",
         {{"rate_per_s", rate},
          {"queries", queries},
          {"alone_ms", {{"p50", alone.p50}, {"p99", alone.p99}, {"max", alone.max}}},
          {"while_ingesting_ms", {{"p50", loaded.p50}, {"p99", loaded.p99}, {"max", loaded.max}}},
          {"while_ingesting_over_2ms", loaded.over_2ms},
          {"frames_ingested_meanwhile_per_s", static_cast<double>(ingested) / loaded_s}}}};
  };
  std::vector<json> runs = {measure("")};
  if (!pg_store.empty()) runs.push_back(measure(pg_store));
  std::filesystem::remove_all(tmp);

  json out = {{"data", data},
              {"frame", {{"width", width}, {"height", height}}},
              {"detections_per_frame", static_cast<double>(detections) / frames.size()},
              {"sync", sync},
              {"frame_nice", nice},
              {"in_process_decode_ms",
               {{"colour_decoded", decode_full_ms}, {"colour_header_only", decode_header_ms}}},
              {"ingest", runs[0]["ingest"]},
              {"nearest", runs[0]["nearest"]},
              {"four_sessions", runs[0]["four_sessions"]}};
  if (runs.size() > 1)
    out["postgresql"] = {{"ingest", runs[1]["ingest"]},
                         {"nearest", runs[1]["nearest"]},
                         {"four_sessions", runs[1]["four_sessions"]}};
  if (as_json) {
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  std::printf("data: %s, %dx%d, %.1f detections per frame, sync=%s, frame workers at nice %d\n",
              data.c_str(), width, height, static_cast<double>(detections) / frames.size(),
              sync.c_str(), nice);
  std::printf("ingest, %d frames, one client:\n", total_frames);
  std::printf("  in process (decode + ingest)  %7.1f frames/s\n", inprocess_fps);
  std::printf(
      "  in process decode             %.2f ms with the colour decoded, %.2f ms with its "
      "header only\n",
      decode_full_ms, decode_header_ms);
  for (const json& run : runs) {
    const json& in = run["ingest"];
    const json& q = run["nearest"];
    const bool pg = run["store"] == "postgresql";
    std::printf("%s:\n", pg ? "PostgreSQL" : "SQLite");
    std::printf("  HTTP + %-10s             %7.1f frames/s (%.2fx of in process)\n",
                pg ? "PostgreSQL" : "SQLite", in["http_frames_per_s"].get<double>(),
                in["http_over_in_process"].get<double>());
    std::printf("  frame latency                 p50 %.1f ms, p99 %.1f ms, max %.1f ms\n",
                in["frame_ms"]["p50"].get<double>(), in["frame_ms"]["p99"].get<double>(),
                in["frame_ms"]["max"].get<double>());
    std::printf("  commit latency                p50 %.2f ms, p99 %.2f ms, max %.2f ms\n",
                in["commit_ms"]["p50"].get<double>(), in["commit_ms"]["p99"].get<double>(),
                in["commit_ms"]["max"].get<double>());
    std::printf("  server stages (mean ms):     ");
    for (const auto& [stage, ms] : in["server_stage_mean_ms"].items()) {
      std::printf(" %s %.1f", stage.c_str(), ms.get<double>());
    }
    std::printf("\n");
    const json& four = run["four_sessions"];
    std::printf(
        "  four sessions, four clients   %7.1f frames/s in all (%.2fx of one client), "
        "frame latency p50 %.1f ms, p99 %.1f ms\n",
        four["aggregate_frames_per_s"].get<double>(), four["over_one_client"].get<double>(),
        four["frame_ms"]["p50"].get<double>(), four["frame_ms"]["p99"].get<double>());
    std::printf("  nearest, %d queries at %d/s:\n", queries, rate);
    std::printf("    alone                       p50 %.3f ms, p99 %.3f ms, max %.3f ms\n",
                q["alone_ms"]["p50"].get<double>(), q["alone_ms"]["p99"].get<double>(),
                q["alone_ms"]["max"].get<double>());
    std::printf(
        "    while another client ingests p50 %.3f ms, p99 %.3f ms, max %.3f ms, %zu above 2 ms "
        "(%.1f frames/s ingested meanwhile)\n",
        q["while_ingesting_ms"]["p50"].get<double>(), q["while_ingesting_ms"]["p99"].get<double>(),
        q["while_ingesting_ms"]["max"].get<double>(),
        q["while_ingesting_over_2ms"].get<std::size_t>(),
        q["frames_ingested_meanwhile_per_s"].get<double>());
  }
  return 0;
}
