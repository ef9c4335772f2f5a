// The CLI's goals in words: `ask PHRASE`, `goal PHRASE | --object ID`, and the session's named
// regions (`regions`, `regions set FILE.json`, `regions clear`).
#include <cmath>
#include <iostream>

#include "cli.h"
#include "semmap/recording/recording.h"

namespace semmap::cli {

namespace {

// The phrase of the command line: its positional words, joined by spaces (quoting is optional).
std::string phraseOf(const Args& args) {
  std::string phrase;
  for (const std::string& w : args.positional) phrase += (phrase.empty() ? "" : " ") + w;
  return phrase;
}

std::optional<Eigen::Vector3f> fromFlag(const Context& ctx, bool& bad) {
  bad = false;
  if (!ctx.args.has("from")) return std::nullopt;
  auto p = parsePoint(ctx.args.get("from"));
  bad = !p;
  return p;
}

void printReading(const proto::PhraseAnswer& a) {
  std::cout << "reading: " << a.reading << "\n";
  for (const proto::PhraseCorrection& c : a.parse.corrections) {
    std::cout << "  read \"" << c.written << "\" as \"" << c.read_as << "\"\n";
  }
}

}  // namespace

int askCommand(Context& ctx) {
  const std::string phrase = phraseOf(ctx.args);
  if (phrase.empty()) return fail(kUsage, "usage: semmap ask PHRASE [--from X,Y,Z]");
  bool bad = false;
  const auto from = fromFlag(ctx, bad);
  if (bad) return fail(kUsage, "--from needs x,y,z in metres");
  Target t = target(ctx);
  if (!t.client) return t.exit_code;
  auto a = t.client->ask(t.id, phrase, from);
  if (!a.ok()) return fail(a.error(), "ask");
  if (ctx.json) {
    printJson(proto::toJson(*a));
    return kOk;
  }
  printReading(*a);
  if (a->region) {
    std::cout << "region " << a->region->name << " (" << a->region->polygon.size()
              << " vertices)\n";
    return kOk;
  }
  const bool how_many = a->parse.object && a->parse.object->determiner == "how many";
  if (how_many) {
    std::cout << a->count << (a->note.empty() ? "" : " (" + a->note + ")") << "\n";
    if (a->objects.empty()) return kOk;
  }
  // The rank's own column unless it is the distance already shown (or the id).
  const bool rank_column = a->rank_by != "distance_m" && a->rank_by != "id";
  std::vector<std::string> header = {"rank", "id", "class", "centroid", "distance_m"};
  if (rank_column) header.push_back(a->rank_by);
  std::vector<std::vector<std::string>> rows;
  for (std::size_t i = 0; i < a->objects.size(); ++i) {
    const proto::RankedObject& r = a->objects[i];
    rows.push_back({std::to_string(i + 1), std::to_string(r.object.id), r.object.class_name,
                    vec3(r.object.centroid), r.distance_m ? fixed(*r.distance_m, 2) : "-"});
    if (rank_column) rows.back().push_back(fixed(r.rank_value, 3));
  }
  printTable(std::cout, header, rows);
  if (a->ambiguous) {
    std::cout << "ambiguous: the phrase asks for one object and " << a->objects.size()
              << " fit; all are listed, best first\n";
  }
  return kOk;
}

int goalCommand(Context& ctx) {
  const std::string phrase = phraseOf(ctx.args);
  const bool by_id = ctx.args.has("object");
  if (phrase.empty() == !by_id) {
    return fail(kUsage, "usage: semmap goal PHRASE | semmap goal --object ID");
  }
  bool bad = false;
  const auto from = fromFlag(ctx, bad);
  if (bad) return fail(kUsage, "--from needs x,y,z in metres");
  client::GoalQuery q;
  if (by_id) {
    const auto v = parseNumber(ctx.args.get("object"));
    if (!v || *v != std::floor(*v) || *v > 4294967295.0) {
      return fail(kUsage, "--object needs an object id");
    }
    q.object = static_cast<std::uint32_t>(*v);
    q.from = from;
  }
  Target t = target(ctx);
  if (!t.client) return t.exit_code;
  proto::Goal g;
  std::optional<proto::PhraseGoal> answer;
  if (by_id) {
    auto r = t.client->goal(t.id, q);
    if (!r.ok()) return fail(r.error(), "goal");
    g = std::move(*r);
  } else {
    auto r = t.client->goal(t.id, phrase, from);
    if (!r.ok()) return fail(r.error(), "goal");
    answer = std::move(*r);
    g = answer->goal;
  }
  if (ctx.json) {
    printJson(answer ? proto::toJson(*answer) : proto::toJson(g));
    return kOk;
  }
  if (answer) printReading(answer->query);
  std::cout << "goal " << vec3(g.position.cast<float>()) << " yaw " << fixed(g.yaw_rad, 3)
            << " rad, ";
  if (g.object) {
    std::cout << "next to " << g.object->class_name << " " << g.object->id << " ("
              << fixed(g.clearance_m, 2) << " m clear)";
  } else if (answer && answer->region) {
    std::cout << "inside region " << answer->region->name;
  }
  std::cout << ", path " << fixed(g.path_length_m, 2) << " m"
            << (g.checked_against_grid ? "" : " (no grid: straight line)") << "\n";
  return kOk;
}

int regionsCommand(Context& ctx) {
  const auto& p = ctx.args.positional;
  const bool list = p.empty();
  const bool set = p.size() == 2 && p[0] == "set";
  const bool clear = p.size() == 1 && p[0] == "clear";
  if (!list && !set && !clear) {
    return fail(kUsage, "usage: semmap regions [set FILE.json | clear]");
  }
  std::vector<proto::Region> regions;
  if (set) {
    auto text = recording::readFile(p[1]);
    if (!text.ok()) return fail(kBadInput, text.error().message);
    nlohmann::json j = proto::parseRequestJson(*text);
    if (j.is_array()) j = nlohmann::json{{"regions", j}};
    proto::RegionList body;
    if (Status st = proto::fromJson(j, body); !st.ok()) {
      return fail(kBadInput, p[1] + ": " + st.error().message);
    }
    regions = std::move(body.regions);
  }
  Target t = target(ctx);
  if (!t.client) return t.exit_code;
  auto r = list ? t.client->regions(t.id) : t.client->putRegions(t.id, regions);
  if (!r.ok()) return fail(r.error(), "regions");
  if (ctx.json) {
    printJson(proto::toJson(proto::RegionList{*r}));
    return kOk;
  }
  std::vector<std::vector<std::string>> rows;
  const auto height = [](const std::optional<double>& z) { return z ? fixed(*z, 2) : "-"; };
  for (const proto::Region& g : *r) {
    rows.push_back(
        {g.name, std::to_string(g.polygon.size()), height(g.floor_z_m), height(g.ceiling_z_m)});
  }
  printTable(std::cout, {"region", "vertices", "floor_z_m", "ceiling_z_m"}, rows);
  return kOk;
}

}  // namespace semmap::cli
