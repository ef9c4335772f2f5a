// semmap: the command-line client of semmapd. One binary, subcommands in the style of git:
//   semmap [--server URL] [--token T] [--json] COMMAND [ARGS]
// Run `semmap --help` or `semmap COMMAND --help`.
#include <cstdlib>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "cli.h"

namespace semmap::cli {
namespace {

struct Command {
  const char* name;
  int (*run)(Context&);
  FlagSpec flags;
  const char* help;
};

const char* kGlobalHelp =
    "usage: semmap [--server URL] [--token TOKEN] [--json] [--session ID|NAME] COMMAND [ARGS]\n"
    "\n"
    "The command-line client of semmapd, the semantic 3D map service.\n"
    "\n"
    "commands:\n"
    "  session create|list|show|delete   manage mapping sessions\n"
    "  replay DIR                        post a recorded sequence (TUM layout) into a session\n"
    "  localize DIR --frame N            where a recorded frame was taken in a session's map\n"
    "  objects                           the objects of a session's map\n"
    "  nearest CLASS                     the nearest object of a class\n"
    "  ask PHRASE                        the objects a phrase denotes (\"the cup on the table\")\n"
    "  goal PHRASE                       a goal pose for a phrase (\"go to the kitchen\")\n"
    "  regions [set FILE.json | clear]   the session's named regions\n"
    "  export --format F -o FILE         the map as ot, bt, ply or json\n"
    "  import FILE                       an OctoMap .ot/.bt into a session\n"
    "  grid set FILE.yaml                a 2D occupancy grid (map_server YAML + image)\n"
    "  health [--wait SECONDS]           whether the server answers\n"
    "\n"
    "global options (anywhere on the line):\n"
    "  --server URL[,URL]  default $SEMMAP_SERVER, else http://127.0.0.1:8080; several: the\n"
    "                      next is tried when one refuses the connection\n"
    "  --token TOKEN       bearer token; default $SEMMAP_TOKEN\n"
    "  --session ID|NAME   the session of objects, nearest, ask, goal, regions, export, import,\n"
    "                      grid and session show/delete, default $SEMMAP_SESSION; of replay\n"
    "                      only when given on the line\n"
    "  --json              print the API's JSON answer instead of a table\n"
    "  --timeout SECONDS   per request (default 60)\n"
    "\n"
    "exit codes: 0 ok, 1 the server refused or failed, 2 bad command line, 3 server unreachable,\n"
    "4 not found (session, object, class), 5 a local file or folder is missing or unreadable,\n"
    "130 interrupted.\n";

const std::vector<Command>& commands() {
  static const std::vector<Command> table = {
      {"session",
       sessionCommand,
       {{"spec", true}, {"voxel", true}, {"method", true}, {"keep-raw", false}},
       "usage: semmap session create NAME [--spec FILE.json] [--voxel M] [--method M] "
       "[--keep-raw]\n"
       "       semmap session list\n"
       "       semmap session show [ID|NAME]\n"
       "       semmap session delete ID|NAME\n"
       "create: --spec is a session specification (proto/openapi.yaml, SessionSpecRequest);\n"
       "  --voxel sets voxel_m (the map resolution), --method the 3D segmentation method (direct, "
       "erosion,\n"
       "  expansion), --keep-raw keeps every posted frame's parts for a later replay.\n"},
      {"replay",
       replayCommand,
       {{"name", true},        {"spec", true},         {"resume", false},      {"rate", true},
        {"masks", true},       {"limit", true},        {"sigma-m", true},      {"sigma-rad", true},
        {"keep-going", false}, {"no-progress", false}, {"format", true},       {"instances", true},
        {"boxes", true},       {"box-class", true},    {"allow-empty", false}, {"camera", true},
        {"association", true}, {"every", true},        {"color", true},        {"depth", true},
        {"camera-info", true}, {"map-frame", true},    {"ground-truth", true}, {"labels", true}},
       "usage: semmap replay DIR|FILE.bag [--format tum|tum-benchmark|scannet|rosbag]\n"
       "                    [--session ID|NAME | --name NAME] [--spec FILE.json] [--resume]\n"
       "                    [--rate HZ] [--masks DIR] [--limit N] [--every N] [--sigma-m M]\n"
       "                    [--sigma-rad R] [--instances DIR | --boxes DIR] [--allow-empty]\n"
       "                    [--camera FILE.yaml] [--association FILE] [--color TOPIC]\n"
       "                    [--depth TOPIC] [--camera-info TOPIC] [--map-frame FRAME]\n"
       "                    [--ground-truth FILE] [--labels scannet|nyu40] [--keep-going]\n"
       "                    [--no-progress]\n"
       "Posts the frames of a recording into a session, one at a time, in order. The format is\n"
       "detected and named (--format overrides): tum (rgb.txt, depth.txt, TUM3.yaml,\n"
       "truth_cam_poses.txt, masks/; frame i has stamp i / rate, default 30 Hz), tum-benchmark\n"
       "(rgb/, depth/, groundtruth.txt; real stamps, depth and poses within 20 ms, the camera\n"
       "from the folder's freiburg1/2/3 or --camera), scannet (color/, depth/, pose/,\n"
       "intrinsic/, instance-filt/ and label-filt/ with scannetv2-labels.combined.tsv) or rosbag\n"
       "(--color, --depth, --camera-info topics, poses from /tf from --map-frame, default world\n"
       "or map, or from --ground-truth). Frames without a pose are skipped and counted.\n"
       "  --instances    per frame <stamp>.png + <stamp>.json, or <stamp>.json of COCO RLE\n"
       "  --boxes        box files NNNN_*.txt (x y w h score), of class --box-class (object)\n"
       "  --allow-empty  frames without masks (the session's 2D segmenter finds its own)\n"
       "  --session      an existing session; otherwise a new one named --name (default: the\n"
       "                 folder's name) is created, with --spec when given\n"
       "  --resume       continue an interrupted replay: frames whose stamp the session's frame\n"
       "                 log already holds are not posted again (use the same --rate)\n"
       "  --sigma-m/-rad the pose uncertainty declared with every frame (default 0)\n"
       "  --limit N      the first N frames only\n"
       "  --keep-going   go on after a frame the server refuses (exit 1 at the end)\n"
       "Ctrl-C stops after the frame in flight; a second Ctrl-C stops at once.\n"},
      {"localize",
       localizeCommand,
       {{"frame", true},
        {"prior-offset", true},
        {"format", true},
        {"masks", true},
        {"instances", true},
        {"boxes", true},
        {"box-class", true},
        {"camera", true},
        {"association", true},
        {"color", true},
        {"depth", true},
        {"camera-info", true},
        {"map-frame", true},
        {"ground-truth", true},
        {"labels", true}},
       "usage: semmap localize DIR|FILE.bag --frame N [--session S] [--prior-offset M[,DEG]]\n"
       "                       [the recording options of replay: --format, --instances, ...]\n"
       "Posts frame N (0 = the first) of a recording to POST .../localize without its pose, and\n"
       "prints where the server found it in the session's map, the error against the\n"
       "recording's own pose, and the matched objects. --prior-offset gives the server the\n"
       "recorded pose moved M metres along x and turned DEG degrees, as a prior with sigmas of\n"
       "the offset. Exit 0 when the answer is accepted, 1 when not (or 422: too few objects).\n"},
      {"objects",
       objectsCommand,
       {{"class", true}, {"min-confidence", true}},
       "usage: semmap objects [--session S] [--class CLASS] [--min-confidence C]\n"},
      {"nearest",
       nearestCommand,
       {{"from", true}, {"min-confidence", true}},
       "usage: semmap nearest CLASS [--session S] [--from X,Y,Z] [--min-confidence C]\n"
       "The object of CLASS nearest to --from (default: the robot's last pose), by path length\n"
       "when the session has an occupancy grid. Exit 4 when the map has no such object.\n"},
      {"ask",
       askCommand,
       {{"from", true}},
       "usage: semmap ask PHRASE [--session S] [--from X,Y,Z]\n"
       "The objects a phrase denotes, best first, and how it was read: \"the cup on the table in\n"
       "the kitchen\", \"the second nearest chair\", \"how many books are on the shelf\" (README,\n"
       "\"Goals in words\"). Nearest, farthest, ordinals and left/right/in front of/behind are "
       "seen\n"
       "from --from (default: the robot's last pose). Exit 4 when the phrase denotes nothing; a\n"
       "word not understood is exit 1, with the closest known words.\n"},
      {"goal",
       goalCommand,
       {{"object", true}, {"from", true}},
       "usage: semmap goal PHRASE [--session S] [--from X,Y,Z]\n"
       "       semmap goal --object ID [--session S] [--from X,Y,Z]\n"
       "A free pose next to the phrase's first object (\"the oven\", \"go to the chair near the "
       "tv\"),\n"
       "or inside the region it names (\"go to the kitchen\"), or next to object ID; facing it,\n"
       "reachable from --from (default: the robot's last pose) over the occupancy grid when the\n"
       "session has one.\n"},
      {"regions",
       regionsCommand,
       {},
       "usage: semmap regions [--session S]\n"
       "       semmap regions set FILE.json [--session S]\n"
       "       semmap regions clear [--session S]\n"
       "Lists, replaces or removes the session's named regions. FILE.json holds\n"
       "{\"regions\": [{\"name\": \"kitchen\", \"polygon\": [[x, y], ...], \"floor_z_m\": 0,\n"
       "\"ceiling_z_m\": 2.5}]} (heights optional), or the list alone.\n"},
      {"export",
       exportCommand,
       {{"format", true},
        {"output", true},
        {"class", true},
        {"box", true},
        {"min-probability", true}},
       "usage: semmap export --format ot|bt|ply|json -o FILE [--session S] [--class C]\n"
       "                     [--box MINX,MINY,MINZ,MAXX,MAXY,MAXZ] [--min-probability P]\n"
       "-o - writes to stdout.\n"},
      {"import",
       importCommand,
       {{"default-class", true}},
       "usage: semmap import FILE.ot|FILE.bt [--session S] [--default-class C]\n"
       "Replaces the session's map with the tree's leaves and regroups its objects.\n"},
      {"grid",
       gridCommand,
       {},
       "usage: semmap grid set FILE.yaml [--session S]\n"
       "The image the YAML names is read relative to the YAML's folder.\n"},
      {"health",
       healthCommand,
       {{"wait", true}},
       "usage: semmap health [--wait SECONDS]\n"
       "Exit 0 when the server answers /healthz; --wait retries until it does.\n"},
  };
  return table;
}

int usage(const std::string& message, const char* help) {
  std::cerr << "semmap: " << message << "\n" << help;
  return kUsage;
}

int run(int argc, char** argv) {
  Context ctx;
  if (const char* s = std::getenv("SEMMAP_SERVER"); s != nullptr && *s != '\0') {
    ctx.options.server = s;
  }
  if (const char* t = std::getenv("SEMMAP_TOKEN"); t != nullptr) ctx.options.token = t;
  if (const char* s = std::getenv("SEMMAP_SESSION"); s != nullptr) {
    ctx.session = s;
    ctx.session_from_env = true;
  }

  const std::vector<std::string> argsv(argv + 1, argv + argc);
  const Command* command = nullptr;
  bool help = false;
  std::vector<std::string> rest;
  for (std::size_t i = 0; i < argsv.size(); ++i) {
    std::string a = argsv[i];
    std::string value;
    bool has_value = false;
    if (a.rfind("--", 0) == 0) {
      if (const auto eq = a.find('='); eq != std::string::npos) {
        value = a.substr(eq + 1);
        a = a.substr(0, eq);
        has_value = true;
      }
    }
    auto take = [&](std::string& out) {
      if (has_value) {
        out = value;
        return true;
      }
      if (i + 1 >= argsv.size()) return false;
      out = argsv[++i];
      return true;
    };
    if (a == "--help" || a == "-h") {
      help = true;
    } else if (a == "--json") {
      ctx.json = true;
    } else if (a == "--server" || a == "--token" || a == "--session" || a == "-s" ||
               a == "--timeout") {
      std::string v;
      if (!take(v)) return usage(a + " needs a value", kGlobalHelp);
      if (a == "--server") ctx.options.server = v;
      if (a == "--token") ctx.options.token = v;
      if (a == "--session" || a == "-s") {
        ctx.session = v;
        ctx.session_from_env = false;
      }
      if (a == "--timeout") {
        const auto t = parseNumber(v);
        if (!t || *t <= 0)
          return usage("--timeout needs a positive number of seconds", kGlobalHelp);
        ctx.options.timeout_s = *t;
      }
    } else if (command == nullptr && a.rfind("-", 0) != 0) {
      for (const Command& c : commands()) {
        if (a == c.name) command = &c;
      }
      if (command == nullptr) return usage("unknown command \"" + a + "\"", kGlobalHelp);
    } else if (command == nullptr) {
      return usage("unknown option " + a, kGlobalHelp);
    } else if (a.rfind("-", 0) == 0 && a.size() > 1) {
      std::string name = a == "-o" ? "output" : a.substr(a.rfind("--", 0) == 0 ? 2 : 1);
      const auto it = command->flags.find(name);
      if (it == command->flags.end()) return usage("unknown option " + a, command->help);
      std::string v;
      if (it->second && !take(v)) return usage(a + " needs a value", command->help);
      if (!it->second && has_value) return usage(a + " takes no value", command->help);
      ctx.args.flags[name] = v;
    } else {
      ctx.args.positional.push_back(a);
    }
  }
  if (command == nullptr) {
    std::cout << kGlobalHelp;
    return help ? kOk : kUsage;
  }
  if (help) {
    std::cout << command->help;
    return kOk;
  }
  return command->run(ctx);
}

}  // namespace
}  // namespace semmap::cli

int main(int argc, char** argv) {
  try {
    return semmap::cli::run(argc, argv);
  } catch (const std::exception& e) {
    // A bug, or input no check foresaw (e.g. a name that is not UTF-8): said, never an abort.
    std::cerr << "semmap: " << e.what() << "\n";
    return semmap::cli::kFailed;
  }
}
