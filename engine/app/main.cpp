// rtmsk: real-time musculoskeletal engine. This file only dispatches subcommands.
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include <algorithm>

#include "cli.hpp"
#include "common/error.hpp"
#include "parsers/xml_util.hpp"

namespace rtmsk::cli {

Percentiles calcPercentiles(std::vector<double> v) {
    Percentiles p;
    if (v.empty()) return p;
    std::sort(v.begin(), v.end());
    const auto at = [&](double q) { return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))]; };
    p.p50 = at(0.5), p.p99 = at(0.99), p.p999 = at(0.999), p.max = v.back();
    return p;
}

Flags parseFlags(int argc, char** argv, const std::vector<std::string>& valueFlags, const std::vector<std::string>& switches) {
    Flags f;
    for (int i = 0; i < argc; ++i) {
        const std::string a = argv[i];
        auto is = [&](const std::vector<std::string>& list) {
            for (const auto& s : list)
                if (a == "--" + s) return true;
            return false;
        };
        if (is(valueFlags)) {
            if (i + 1 >= argc) throw Error("option " + a + " needs a value");
            f.values[a.substr(2)] = argv[++i];
        } else if (is(switches)) {
            f.values[a.substr(2)] = "1";
        } else {
            throw Error("unknown option '" + a + "' (try rtmsk help)");
        }
    }
    return f;
}

std::optional<std::pair<double, double>> parseTimeRange(const Flags& flags) {
    if (!flags.has("time-range")) return std::nullopt;
    const std::string tr = flags.get("time-range");
    const auto comma = tr.find(',');
    double a = 0, b = 0;
    if (comma == std::string::npos || !text::parseDoubleToken(tr.substr(0, comma), a) || !text::parseDoubleToken(tr.substr(comma + 1), b))
        throw Error("--time-range needs 't0,t1', got '" + tr + "'");
    return std::pair{a, b};
}

}  // namespace rtmsk::cli

namespace {

struct Command {
    const char* name;
    const char* usage;
};

// Every subcommand's options, all of them: `rtmsk <command> --help` prints its entry.
const Command kCommands[] = {
    {"demo",
     "rtmsk demo [--seconds 5] [--workers 2] [--noise-mm 1.0] [--out-dir rtmsk-demo] [--instance rtmsk]\n"
     "  the whole pipeline on the embedded model with the synthetic driver, then how well it recovered the known angles\n"
     "  --seconds     length of the synthetic trial (s, at 100 Hz, in real time)\n"
     "  --workers     IK worker processes\n"
     "  --noise-mm    Gaussian marker noise (mm, standard deviation)\n"
     "  --out-dir     where the configuration and the recorded tables go\n"
     "  --instance    shared-memory instance name (run two demos side by side with two names)"},
    {"ik",
     "rtmsk ik --setup <ik_setup.xml>    an OpenSim IK setup, run as OpenSim's IK tool would\n"
     "rtmsk ik --model <m.osim> --trc <markers.trc> --out <result.mot> [options]\n"
     "  --setup <xml>               OpenSim InverseKinematicsTool setup; the flags below override it\n"
     "  --model, --trc, --out       model, markers, output motion (.mot)\n"
     "  --c3d <trial.c3d>           markers from a C3D instead of a TRC\n"
     "  --axes x,z,-y               the C3D lab's axes as the model's (default: as recorded)\n"
     "  --tasks <xml>               an IKTaskSet (default: every marker in both model and TRC, weight 1)\n"
     "  --results-dir <dir>         where the marker-error and marker-location reports go (default: the setup's\n"
     "                              results_directory, else the output's folder)\n"
     "  --accuracy 1e-5             solver accuracy\n"
     "  --constraint-weight inf     couplers: inf = exact, a number = penalty weight\n"
     "  --time-range t0,t1          frames to solve\n"
     "  --min-markers N             a frame with fewer markers is flagged invalid (default: half the marker tasks, at least 3)\n"
     "  --report-errors             write <name>_ik_marker_errors.sto (OpenSim's columns, then converged, markers_used,\n"
     "                              markers_rejected, valid)\n"
     "  --report-marker-locations   write <name>_ik_model_marker_locations.sto\n"
     "  --quiet                     no progress bar or loader warnings"},
    {"id",
     "rtmsk id --setup <id_setup.xml>    an OpenSim ID setup, run as OpenSim's ID tool would\n"
     "rtmsk id --model <m.osim> --coordinates <ik.mot> --out <id.sto> [options]\n"
     "  --setup <xml>               OpenSim InverseDynamicsTool setup; the flags below override it\n"
     "  --external-loads <xml>      OpenSim ExternalLoads file\n"
     "  --c3d <trial.c3d>           the plates of a C3D instead: each to the foot nearest its centre of pressure,\n"
     "                              or --bodies calcn_r,calcn_l; --axes and --min-load as for rtmsk convert\n"
     "  --cutoff 6                  low-pass cut-off for the coordinates (Hz; negative: none)\n"
     "  --normalize none|mass|mass-height   the joint loads per kg of body mass (moments also per metre of --height)\n"
     "  --height <m>                the subject's height, for --normalize mass-height\n"
     "  writes <out> (OpenSim's columns, in its order) and <out stem>_joint_loads.sto: each joint's load on its\n"
     "  child in the child's and the parent's frame, and its centre (<joint>_on_<child>_in_<frame>_fx ... _mz)\n"
     "  --time-range t0,t1          frames to solve\n"
     "  --quiet                     no loader warnings"},
    {"so",
     "rtmsk so --setup <analyze_setup.xml> [--model m.osim] [--coordinates ik.mot] [--external-loads grf.xml]\n"
     "         [--results-dir DIR] [--quiet]\n"
     "  static optimisation from an OpenSim AnalyzeTool setup with a StaticOptimization analysis, run as OpenSim\n"
     "  runs it: the coordinates low-passed and splined as the AnalyzeTool does, the model's muscles (their\n"
     "  force-length-velocity at full activation with a rigid tendon when use_muscle_physiology is true) and the\n"
     "  force_set_files' CoordinateActuators, activation exponent as set. Writes <name>_StaticOptimization_activation.sto\n"
     "  and _force.sto into the results directory; a frame that does not converge is listed (exit status 3)\n"
     "  the flags override the setup's files"},
    {"scale",
     "rtmsk scale --setup <scale_setup.xml> [--out-dir DIR] [--model generic.osim] [--static static.trc] [--quiet]\n"
     "  an OpenSim ScaleTool setup, run as OpenSim's scale tool would: the generic model with the setup's marker set,\n"
     "  scaled by its measurements and manual scales (in scaling_order), masses to the subject's, then the markers\n"
     "  placed on the static pose (MarkerPlacer). Writes the setup's outputs: scaled model, applied scale set, placed\n"
     "  model, static-pose motion, marker set\n"
     "  --out-dir   where the outputs go (default: the setup's paths, relative to its folder)\n"
     "  --model     the generic model, instead of the setup's model_file\n"
     "  --static    the static trial (TRC), instead of the setup's marker_file\n"
     "  --quiet     no per-measurement lines"},
    {"latency",
     "rtmsk latency pipeline.toml [--rate 200,1000,2000] [--seconds 10] [--compare other.toml] [--readers N]\n"
     "              [--reader-cpus 0,1] [--report DIR]\n"
     "  the latency benchmark of this machine: runs the pipeline file (its pinning, real-time settings and driver;\n"
     "  --rate needs the synthetic driver) at each rate, interleaved with --compare's file, with N feedback readers\n"
     "  (--reader-cpus pins them, in turn, to those CPUs);\n"
     "  prints every span's p50/p99/p99.9/max, dropped and lost frames, and the floor (the layout's hand-offs between\n"
     "  processes x the one-way wake of a sleeping process measured here at that rate, + the IK solve) with\n"
     "  end-to-end's ratio to it; writes DIR/latency.csv and an end_to_end.svg histogram per run (default DIR:\n"
     "  rtmsk-latency)"},
    {"imu",
     "rtmsk imu place --setup <imuPlacer.xml> [--model m.osim] [--orientations calib.sto] [--output calibrated.osim] [--quiet]\n"
     "  OpenSense's IMUPlacer: each orientation column <body>_imu is placed on that body (at its mass centre) so that\n"
     "  the model's default pose reads the first row's orientation, after sensor_to_opensim_rotations and the heading\n"
     "  correction (base_imu_label, base_heading_axis). Writes the calibrated model (OpenSim 4 format, IMU frames and\n"
     "  IMU components added) that rtmsk and OpenSim both load"},
    {"convert",
     "rtmsk convert <trial.c3d> [--out-dir DIR] [--axes x,z,-y] [--model m.osim | --bodies calcn_r,calcn_l] [--min-load 0] [--quiet]\n"
     "  a C3D as the files OpenSim's tools read: DIR/<trial>.trc (markers, m), DIR/<trial>_grf.mot (each plate's\n"
     "  load on the subject at every analog sample: <n>_ground_force_v*, _force_p*, _torque_*) and\n"
     "  DIR/<trial>_external_loads.xml (which body each plate's load acts on)\n"
     "  --out-dir   where the files go (default: beside the C3D)\n"
     "  --axes      the lab's axes as the model's, e.g. x,z,-y for a Z-up lab and OpenSim's Y-up (default: as recorded)\n"
     "  --model     assign each plate to the foot (calcn_* body) whose markers are nearest its centre of pressure\n"
     "              during contact, printed with the distances\n"
     "  --bodies    the body of each plate, in plate order (- leaves a plate out)\n"
     "  --min-load  below this normal force (N) a plate's point is its centre, not its centre of pressure\n"
     "              (default 0: OpenSim's C3D reader's values)"},
    {"analyze",
     "rtmsk analyze delay (--setup <ik_setup.xml> --external-loads <grf.xml> | --c3d <trial.c3d> --model <m.osim> [--axes x,z,-y])\n"
     "                    [--out-dir DIR] [--from 1] [--to 80] [--step 1] [--reference-cutoff 6] [--quiet]\n"
     "  which real-time filter cut-off to choose: IK once, then for each cut-off the pipeline's causal filter and ID\n"
     "  against OpenSim's offline ID chain (zero-phase at --reference-cutoff): the delay by cross-correlation, and\n"
     "  the joint-moment RMSE and time-aligned RMSE over gait cycles (from contact to contact of a ground load);\n"
     "  the two minima bound the choice. Writes DIR/delay_analysis.csv, .svg and .txt (default DIR: <trial>_delay)"},
    {"doctor",
     "rtmsk doctor [pipeline.toml]\n"
     "  is this PC ready for real-time work: isolated cores (isolcpus, nohz_full, rcu_nocbs), CPU governor and\n"
     "  boost, RLIMIT_RTPRIO / RLIMIT_MEMLOCK / capabilities, transparent huge pages, swap, clocksource, irqbalance;\n"
     "  with a pipeline file also its [cpus] (shared or non-isolated cores, SMT siblings, spinning stages sharing a\n"
     "  core) and realtime settings. Each finding comes with a remedy; exit status 1 on a blocking problem"},
    {"run",
     "rtmsk run <pipeline.toml>\n"
     "  the real-time pipeline: acquisition, IK workers, sequencer, filter, inverse dynamics and recorder as\n"
     "  isolated, pinned processes over shared memory; Ctrl-C stops it cleanly. The TOML's keys are in the README."},
    {"probe",
     "rtmsk probe --plugin <driver> [--option key=value]... [--frames N] [--seconds S] [--trc out.trc] [--grf out.mot] [--quiet]\n"
     "  is my camera streaming? connects a driver plugin and prints the rate and its jitter, the markers present\n"
     "  and missing, plate loads and lost device frames; records what arrived as a TRC and a GRF .mot\n"
     "  --plugin  qualisys, natnet, ximu3, ngimu, c3d-replay, file-replay, orientation-replay, synthetic, or a .so path\n"
     "  --option  a driver option (repeat), e.g. --option host=10.0.0.2\n"
     "  --frames  stop after N frames;  --seconds  stop after S seconds (default 10 when neither is given)\n"
     "  --trc     write the markers (m, model axes)\n"
     "  --grf     write the plate loads: <plate>_ground_force_v*, _force_p*, _torque_* per plate"},
    {"simulate",
     "rtmsk simulate qtm|natnet --c3d <trial.c3d> [--host 127.0.0.1] [--port P] [--rate Hz] [--no-loop] [--seconds S]\n"
     "                 [--multicast 239.255.42.99] [--version 3.0]\n"
     "rtmsk simulate ximu3|ngimu --orientations <quaternion .sto> [--host 127.0.0.1] [--port 9000] [--speed 1] [--ascii]\n"
     "                 [--no-loop] [--seconds S]\n"
     "  serves a recorded trial as the vendor's real-time server would stream it live, for tests, demos and\n"
     "  labs without the cameras\n"
     "  qtm       Qualisys Track Manager RT protocol on TCP (default port 22223), UDP streaming on request\n"
     "  natnet    OptiTrack Motive: commands on UDP (default port 1510), frames to port 1511 (unicast to each\n"
     "            connected client, or to --multicast group)\n"
     "  ximu3     one x-io x-IMU3 per column of an OpenSense orientation file, each sending its Quaternion and\n"
     "            Inertial messages over UDP to --host, port --port + column, stamped by a clock of its own\n"
     "  ngimu     the same as x-io NGIMUs: OSC bundles of /sensors and /quaternion, time-tagged by each device\n"
     "  --host    address to serve on (default loopback only)\n"
     "  --rate    frames per second (default: the trial's)\n"
     "  --no-loop end the measurement after the last frame (QTM sends NoMoreData)\n"
     "  --seconds stop serving after this long\n"
     "  --version the NatNet version to speak (3.0, 3.1, 4.0, 4.1)\n"
     "  --speed   ximu3: times the file's own rate;  --ascii  ximu3: ASCII messages instead of binary"},
    {"top",
     "rtmsk top [instance] [--once]\n"
     "  live view of a running pipeline: stage rates, ring fill, drops, latency percentiles\n"
     "  --once   print one sample and exit"},
    {"view",
     "rtmsk view [instance] [--port 8080] [--address 127.0.0.1]\n"
     "  live web page of a running pipeline: angle and moment plots, stick figure\n"
     "  --port      TCP port\n"
     "  --address   address to listen on (default loopback only)"},
};

void printUsage() {
    std::puts("rtmsk - real-time musculoskeletal engine\n\nusage:");
    for (const Command& c : kCommands) std::printf("  rtmsk %-6s  (rtmsk %s --help)\n", c.name, c.name);
    std::puts("  rtmsk help [command]");
}

bool asksForHelp(int argc, char** argv) {
    for (int i = 2; i < argc; ++i)
        if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) return true;
    return false;
}

const Command* findCommand(const char* name) {
    for (const Command& c : kCommands)
        if (!std::strcmp(c.name, name)) return &c;
    return nullptr;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 2 || !std::strcmp(argv[1], "help") || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
        if (argc >= 3 && findCommand(argv[2])) {
            std::puts(findCommand(argv[2])->usage);
            return 0;
        }
        printUsage();
        return argc < 2 ? 2 : 0;
    }
    const std::string command = argv[1];
    if (const Command* c = findCommand(argv[1]); c && asksForHelp(argc, argv)) {
        std::puts(c->usage);
        return 0;
    }
    try {
        if (command == "ik") return rtmsk::cli::runIk(argc - 2, argv + 2);
        if (command == "run") return rtmsk::cli::runPipelineCommand(argc - 2, argv + 2);
        if (command == "probe") return rtmsk::cli::runProbe(argc - 2, argv + 2);
        if (command == "simulate") return rtmsk::cli::runSimulate(argc - 2, argv + 2);
        if (command == "top") return rtmsk::cli::runTop(argc - 2, argv + 2);
#ifdef RTMSK_WITH_VIEW
        if (command == "view") return rtmsk::cli::runView(argc - 2, argv + 2);
#endif
        if (command == "__stage") return rtmsk::cli::runStageCommand(argc - 2, argv + 2);
        if (command == "id") return rtmsk::cli::runId(argc - 2, argv + 2);
        if (command == "so") return rtmsk::cli::runSo(argc - 2, argv + 2);
        if (command == "scale") return rtmsk::cli::runScale(argc - 2, argv + 2);
        if (command == "imu") return rtmsk::cli::runImu(argc - 2, argv + 2);
        if (command == "latency") return rtmsk::cli::runLatency(argc - 2, argv + 2);
        if (command == "convert") return rtmsk::cli::runConvert(argc - 2, argv + 2);
        if (command == "analyze") return rtmsk::cli::runAnalyze(argc - 2, argv + 2);
        if (command == "doctor") return rtmsk::cli::runDoctor(argc - 2, argv + 2);
        if (command == "demo") return rtmsk::cli::runDemo(argc - 2, argv + 2);
        std::fprintf(stderr, "rtmsk: unknown command '%s'\n\n", command.c_str());
        printUsage();
        return 2;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "rtmsk %s: error: %s\n", command.c_str(), e.what());
        return 1;
    }
}
