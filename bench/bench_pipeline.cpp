// Pipeline benchmark, driving `rtmsk run` as a user would:
//  (a) throughput against the number of IK workers, replaying as fast as
//      possible (the RTOSIM Figure 4 experiment), gait2392 (case J) and the
//      Rajagopal model with patella couplers (case L);
//  (b) end-to-end latency, acquisition stamp to ID done, with gait2392 replayed
//      at 200 Hz and at 2 kHz (the file replayed at 200/60x and 2000/60x),
//      through `rtmsk latency`, for each layout of stages per process
//      (isolated, fused, fused_with_recorder, fused_with_ik with 2 IK
//      workers; fused and fused_with_ik with one) in turn, which measures in the
//      same run the floor: the layout's hand-offs x the one-way wake of a
//      sleeping process at that rate, plus the IK solve; the ratio to it is
//      the figure to quote, beside the stages' CPU use.
//  (b2) the feedback chain: IK -> ID -> static optimisation -> joint
//      reactions -> a reader, gait2392 at 200 Hz in the default layout with
//      1 and 2 IK workers, against the floor rtmsk latency measures (the
//      hand-offs' wakes + the IK solve + SO's and the reactions' own work);
//      with --only latency after (b), or alone with --only chain.
//  (c) paced throughput: the replay paced at rising rates (2 IK workers,
//      gait2392 with plates, the recorder writing every frame), each for
//      --seconds, the dropped and lost frames counted: the highest rate
//      without a drop is the pipeline's sustained throughput.
//   bench_pipeline [--seconds 10] [--max-workers 4] [--soak-minutes 0]
//                  [--only throughput|latency|chain|paced] [--cpus 2,3,4,5,6,7,8] [--wait sleep|spin]
//                  [--readers 4]
// --soak-minutes 10 runs the 2 kHz case for that long (the no-loss soak).
// --cpus pins the latency run's stages, in the order acquisition, IK worker 0,
// IK worker 1, sequencer, filter, dynamics, recorder (the list wraps round);
// --wait spin makes the stages on the latency path busy-spin (realtime.wait),
// which only pays on dedicated cores.
// --readers N repeats the latency runs with N feedback readers (each taking
// every frame) attached, beside the runs with none.
// The replay source is paced by the wall clock and never waits for the
// pipeline (a full queue drops, counted), so latency is not understated by
// coordinated omission; dropped frames are reported beside it.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "machine_info.hpp"

namespace {

// Each run replaces the last one's recording (the bench's own scratch folder).
std::string run(const std::string& config) { return rtmsk::bench::runOrExit(std::string(RTMSK_EXE) + " run " + config + " --overwrite"); }

// The user's latency tool on `config` at its own rate, with `readers` feedback readers.
std::string measureLatency(const std::string& config, double seconds, int readers) {
    char args[128];
    std::snprintf(args, sizeof args, " --seconds %g --readers %d --report /tmp/rtmsk_bench_latency --overwrite", seconds, readers);
    return rtmsk::bench::runOrExit(std::string(RTMSK_EXE) + " latency " + config + args);
}

struct Placement {
    std::vector<int> cpus;  // empty: not pinned
    bool spin = false;
};

// layout: layout.processes' name ("isolated", "fused", "fused_with_recorder", "fused_with_ik"); empty: the default.
// extra: more sections, as TOML text.
std::string writeConfig(const std::string& name, bool rajagopal, int workers, double speed, long long frames,
                        const Placement& placement = {}, const std::string& layout = "", const std::string& extra = "") {
    const std::string d = rtmsk::bench::findDataDir();
    const std::string g = d + "/opensim-models/Pipelines/Gait2392_Simbody/";
    const std::string r = d + "/opensim-models_c71a184/Pipelines/Rajagopal/";
    const std::string path = "/tmp/rtmsk_bench_" + name + ".toml";
    std::ofstream f(path);
    f << "instance = \"bench" << name << "\"\n[model]\nfile = \""
      << (rajagopal ? r + "outputReference/subject01_registered.osim" : g + "OutputReference/subject01_simbody.osim") << "\"\n[ik]\nworkers = "
      << workers << "\naccuracy = " << (rajagopal ? "1e-4" : "1e-5") << "\n[driver]\nplugin = \"" << RTMSK_PLUGIN_DIR
      << "/rtmsk_driver_file_replay.so\"\n[driver.options]\ntrc = \"" << (rajagopal ? r + "subject01_run.trc" : g + "subject01_walk1.trc")
      << "\"\nspeed = \"" << speed << "\"\nloop = \"1\"\nmax_frames = \"" << frames << "\"\n";
    if (!rajagopal) f << "external_loads = \"" << g << "subject01_walk1_grf.xml\"\n[loads]\nbodies = [\"calcn_r\", \"calcn_l\"]\n";
    f << "[filter]\ncutoff_hz = 6\n[channels]\ncapacity = 4096\n[output]\ndirectory = \"/tmp/rtmsk_bench_" << name << "_out\"\n";
    if (placement.spin) f << "[realtime]\nwait = \"spin\"\n";
    f << extra;
    if (!layout.empty()) f << "[layout]\nprocesses = \"" << layout << "\"\n";
    if (!placement.cpus.empty()) {
        const auto& c = placement.cpus;
        const auto at = [&](std::size_t i) { return c[i % c.size()]; };
        f << "[cpus]\nacquisition = " << at(0) << "\nik = [";
        for (int w = 0; w < workers; ++w) f << (w ? ", " : "") << at(1 + static_cast<std::size_t>(w));
        const std::size_t next = 1 + static_cast<std::size_t>(workers);
        // Stages that share a process share its CPU: the chain takes the first's.
        const bool fused = layout.rfind("fused", 0) == 0, withRecorder = layout == "fused_with_recorder";
        f << "]\n";
        if (layout == "fused_with_ik" && workers > 1) {  // the stages after IK run on whichever worker holds the baton
            f << "recorder = " << at(next) << "\n";
            return path;
        }
        const std::size_t sequencer = layout == "fused_with_ik" ? 1 : next;  // the one worker's
        f << "sequencer = " << at(sequencer) << "\nfilter = " << at(fused ? sequencer : next + 1)
          << "\ndynamics = " << at(fused ? sequencer : next + 2) << "\nrecorder = " << at(withRecorder ? next : next + 3) << "\n";
    }
    return path;
}

void measureLayouts(const Placement& placement, double seconds, double soakMinutes, int readers);
void measureFeedbackChain(const Placement& placement, double seconds, int readers);

}  // namespace

int main(int argc, char** argv) {
    const rtmsk::bench::CommandLine args(
        argc, argv, "the pipeline: throughput per layout and workers, latency against its floor, paced throughput, a soak",
        {{"--seconds", "10", "seconds per run"},
         {"--max-workers", "4", "throughput with 1 to this many IK workers"},
         {"--soak-minutes", "0", "a soak at 200 Hz this long after the rest, 0 for none"},
         {"--only", "", "throughput, latency, chain (the feedback chain's latency alone) or paced (none: all)"},
         {"--cpus", "", "pin the stages to these CPUs, a comma-separated list (none: not pinned)"},
         {"--wait", "sleep", "sleep or spin: realtime.wait for the runs"},
         {"--readers", "0", "feedback readers taking every frame in the latency runs"}});
    const double seconds = args.getNumber("--seconds"), soakMinutes = args.getNumber("--soak-minutes");
    const int maxWorkers = args.getInt("--max-workers"), readers = args.getInt("--readers");
    const std::string only = args.getChoice("--only", {"", "throughput", "latency", "chain", "paced"});
    Placement placement;
    placement.spin = args.getChoice("--wait", {"sleep", "spin"}) == "spin";
    if (!std::regex_match(args.getText("--cpus"), std::regex("([0-9]+(,[0-9]+)*)?"))) {
        std::fprintf(stderr, "bench_pipeline: --cpus takes CPU numbers separated by commas, not '%s'\n", args.getText("--cpus").c_str());
        return 2;
    }
    std::stringstream list(args.getText("--cpus"));
    for (std::string item; std::getline(list, item, ',');) placement.cpus.push_back(std::stoi(item));
    args.begin();
    if (only == "paced") {
        std::printf("\n(c) paced throughput, gait2392 with 2 plates, 2 IK workers, %g s per rate, the recorder writing every frame\n", seconds);
        double sustained = 0;
        for (double rate : {2000.0, 4000.0, 6000.0, 8000.0, 10000.0, 12000.0, 14000.0, 16000.0}) {
            const std::string out = run(writeConfig("paced", false, 2, rate / 60.0, static_cast<long long>(rate * seconds), placement));
            const double acquired = rtmsk::bench::findNumber(out, "frames acquired ([0-9]+)"),
                         dropped = rtmsk::bench::findNumber(out, "dropped at acquisition \\(IK behind\\) ([0-9]+)"),
                         lost = rtmsk::bench::findNumber(out, "lost in the pipeline ([0-9]+)"), recorded = rtmsk::bench::findNumber(out, "recorded ([0-9]+)"),
                         lapped = rtmsk::bench::findNumber(out, "recorder lapped ([0-9]+)");
            std::printf("  %6.0f frames/s: acquired %8.0f  dropped %7.0f  lost %5.0f  recorder lapped %5.0f  recorded %8.0f\n", rate, acquired, dropped,
                        lost, lapped, recorded);
            std::fflush(stdout);
            if (dropped == 0 && lost == 0 && lapped == 0 && recorded == acquired && acquired > 0) sustained = rate;
            else break;
        }
        std::printf("  sustained without a drop: %.0f frames/s\n", sustained);
        return 0;
    }
    if (only != "latency" && only != "chain") {
        std::printf("\n(a) throughput, replay as fast as possible (frames/s, first acquired to last ID done)\n");
        std::printf("  %-46s", "model \\ IK workers (layout: the default)");
        for (int w = 1; w <= maxWorkers; ++w) std::printf(" %9d", w);
        std::printf("\n");
        // The default layout (fused_with_ik: the workers run the stages after
        // IK themselves), then those stages in a process of their own (fused).
        for (bool raj : {false, true})
            for (const char* layout : {"", "fused"}) {
                const std::string model = raj ? "Rajagopal + couplers (L), 41 mk" : "gait2392 (J), 31 mk, 2 plates";
                std::printf("  %-46s", (model + (*layout ? ", fused" : "")).c_str());
                for (int w = 1; w <= maxWorkers; ++w) {
                    const std::string out = run(writeConfig("tp", raj, w, 0, 20000, {}, layout));
                    std::printf(" %9.0f", rtmsk::bench::findNumber(out, "throughput ([0-9.]+) frames/s"));
                    std::fflush(stdout);
                }
                std::printf("\n");
            }
    }
    if (only == "throughput") return 0;
    if (only != "chain") measureLayouts(placement, seconds, soakMinutes, readers);
    measureFeedbackChain(placement, seconds, readers);
    return 0;
}

namespace {

void measureLayouts(const Placement& placement, double seconds, double soakMinutes, int readers) {
    std::printf(
        "\n(b) end-to-end latency, acquisition stamp -> ID done, gait2392 with 2 plates, %s, waits: %s;\n"
        "    each layout of stages per process (layout.processes) and number of IK workers (w) in turn at each rate; the floor is\n"
        "    the layout's hand-offs x the one-way wake of a sleeping process measured in the same run, + the IK solve's p50; CPU: the\n"
        "    stages' CPU time / wall time\n",
        placement.cpus.empty() ? "not pinned" : "pinned", placement.spin ? "busy-spin" : "spin then futex");
    std::printf("  %-20s %2s %6s %3s %8s %8s %8s %8s %8s %7s %7s %6s %8s\n", "layout", "w", "Hz", "rd", "p50 us", "p99 us", "p99.9 us",
                "max us", "floor us", "p50/fl", "p99/fl", "CPU", "drop/lost");
    const struct {
        const char* name;
        int workers;
    } layouts[] = {{"isolated", 2}, {"fused", 2}, {"fused_with_recorder", 2}, {"fused_with_ik", 2}, {"fused", 1}, {"fused_with_ik", 1}};
    for (int attached : readers > 0 ? std::vector<int>{0, readers} : std::vector<int>{0})
        for (double rate : {200.0, 2000.0})
            for (const auto& l : layouts) {
                const std::string layout = l.name;
                const double secs = soakMinutes > 0 && rate == 2000.0 ? soakMinutes * 60 : seconds;
                const std::string out = measureLatency(writeConfig("lat_" + layout + std::to_string(l.workers), false, l.workers,
                                                                   rate / 60.0, static_cast<long long>(rate * secs), placement, layout),
                                                       secs, attached);
                const rtmsk::bench::SpanRow e2e = rtmsk::bench::findSpan(out, "end_to_end_us");
                std::printf("  %-20s %2d %6.0f %3d %8.1f %8.1f %8.1f %8.1f %8.1f %7.2f %7.2f %6.2f %4.0f/%.0f\n", l.name, l.workers, rate,
                            attached, e2e.p50, e2e.p99, e2e.p999, e2e.max, rtmsk::bench::findNumber(out, "= ([0-9.]+) us; end-to-end"),
                            rtmsk::bench::findNumber(out, "end-to-end p50 is ([0-9.]+) x"),
                            rtmsk::bench::findNumber(out, "floor, p99 ([0-9.]+) x"),
                            rtmsk::bench::findNumber(out, "stages' CPU ([0-9.]+) cores"),
                            rtmsk::bench::findNumber(out, "dropped ([0-9]+),"), rtmsk::bench::findNumber(out, "lost ([0-9]+),"));
                std::fflush(stdout);
            }
}

// The feedback chain a lab runs for knee-load biofeedback: IK -> ID ->
    // static optimisation -> joint reactions (every joint) and knee contact
// -> a reader, in the default layout, at 200 Hz; the floor adds the
// solvers' own work (rtmsk latency names each).
void measureFeedbackChain(const Placement& placement, double seconds, int readers) {
    std::printf("\n(b2) the feedback chain IK -> ID -> SO -> joint reactions -> %d reader(s), gait2392 with its 92 muscles and 23 reserves, "
                "the default layout, 200 Hz\n", std::max(1, readers));
    std::printf("  %2s %8s %8s %8s %8s %8s %8s %8s %8s %7s %7s %10s %10s %9s %6s %8s\n", "w", "p50 us", "p99 us", "p99.9 us", "max us", "IK us", "SO us",
                "JR us", "floor us", "p50/fl", "p99/fl", "reader p50", "reader p99", "rd p50/fl", "CPU", "drop/lost");
    const std::string reactions = "[muscles]\nenabled = true\nreserves = \"" + rtmsk::bench::findDataDir() +
                                  "/opensim46/caseJ_so/subject01_SO_Actuators.xml\"\n[joint_reactions]\njoints = \"all\"\n"
                                  "knee_contact = [\"knee_r\", \"knee_l\"]\n";
    for (int workers : {1, 2}) {
        const std::string out = measureLatency(writeConfig("chain" + std::to_string(workers), false, workers, 200.0 / 60.0,
                                                           static_cast<long long>(200 * seconds), placement, "", reactions),
                                               seconds, std::max(1, readers));
        const rtmsk::bench::SpanRow e2e = rtmsk::bench::findSpan(out, "end_to_end_us");
        std::printf("  %2d %8.1f %8.1f %8.1f %8.1f %8.1f %8.1f %8.1f %8.1f %7.2f %7.2f %10.1f %10.1f %9.2f %6.2f %4.0f/%.0f\n", workers, e2e.p50, e2e.p99, e2e.p999,
                    e2e.max, rtmsk::bench::findNumber(out, "the IK solve ([0-9.]+) us"), rtmsk::bench::findNumber(out, "static optimisation ([0-9.]+) us"),
                    rtmsk::bench::findNumber(out, "joint reactions ([0-9.]+) us"), rtmsk::bench::findNumber(out, "= ([0-9.]+) us; end-to-end"),
                    rtmsk::bench::findNumber(out, "end-to-end p50 is ([0-9.]+) x"), rtmsk::bench::findNumber(out, "floor, p99 ([0-9.]+) x"),
                    rtmsk::bench::findNumber(out, "frames\\): p50 ([0-9.]+) us"), rtmsk::bench::findNumber(out, "frames\\): p50 [0-9.]+ us, p99 ([0-9.]+) us"),
                    rtmsk::bench::findNumber(out, "p50 ([0-9.]+) x the floor with the reader's hand-off"),
                    rtmsk::bench::findNumber(out, "stages' CPU ([0-9.]+) cores"), rtmsk::bench::findNumber(out, "dropped ([0-9]+),"),
                    rtmsk::bench::findNumber(out, "lost ([0-9]+),"));
        std::fflush(stdout);
    }
}

}  // namespace
