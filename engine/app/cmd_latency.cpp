// rtmsk latency: the user's latency benchmark. Runs the pipeline file (its
// pinning, real-time settings and driver) at each rate, interleaved with a
// second file when --compare is given, and reports what each frame's
// latency was made of, against the floor this machine can offer: the same
// number of cross-process wake-ups, measured here at the same rate, plus the
// solvers' own work (IK, and static optimisation and the joint reactions
// where they run). Writes a CSV of every span's percentiles and an SVG histogram of
// end-to-end latency per run.
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <thread>

#include <toml++/toml.h>

#include "cli.hpp"
#include "common/svg_figure.hpp"
#include "common/cpus.hpp"
#include "common/error.hpp"
#include "common/text.hpp"
#include "io/table_io.hpp"
#include "pipeline/config.hpp"
#include "pipeline/registry.hpp"
#include "pipeline/supervisor.hpp"
#include "rtmsk/reader.hpp"
#include "shm/wait.hpp"

namespace rtmsk::cli {

namespace {

// The critical path's hand-offs between processes: one fewer than the
// processes hosting its stages (every stage but the sink, the recorder):
// 4 in the isolated layout (acquisition -> IK -> sequencer -> filter -> ID),
// 2 in the fused one (acquisition -> IK -> sequencer+filter+ID).
int countHandOffs(const pipeline::PipelineConfig& c) {
    int processes = 0;
    for (const pipeline::ProcessSpec& p : pipeline::getProcessLayout(c))
        if (p.getHead().output) ++processes;
    return processes - 1;
}

// The solvers' own work a frame waits for, p50 (us): the IK solve (its
// span has a stamp at each end) and, where they run, the muscles' and the
// joint reactions' spans, less the wake-up that feeds each from another
// process (counted among the hand-offs already).
struct SolverWork {
    double ikUs = 0, musclesUs = 0, reactionsUs = 0;
    double getTotal() const { return ikUs + musclesUs + reactionsUs; }
};
SolverWork calcSolverWork(const pipeline::PipelineConfig& c, const Table& spans, const std::vector<Percentiles>& p, double wakeUs) {
    const auto headsAProcess = [&](const std::string& role) {
        for (const pipeline::ProcessSpec& process : pipeline::getProcessLayout(c))
            if (process.getHead().role == role) return true;
        return false;
    };
    const auto p50 = [&](const char* span) {
        const int col = spans.findColumn(span);
        return col < 0 ? 0.0 : p[static_cast<std::size_t>(col)].p50;
    };
    const auto work = [&](const char* span, const char* role) { return std::max(0.0, p50(span) - (headsAProcess(role) ? wakeUs : 0.0)); };
    SolverWork w;
    w.ikUs = p50("ik_start_to_ik_end_us");  // stamped at the solve's start and end: the solve alone
    if (c.muscles.enabled) w.musclesUs = work("id_done_to_muscles_done_us", "muscles");
    if (c.jointReactions.enabled) w.reactionsUs = work("muscles_done_to_reactions_done_us", "joint_reactions");
    return w;
}

// CPU seconds used by this process's children that have ended (the stages).
double getChildrenCpuSeconds() {
    rusage u{};
    getrusage(RUSAGE_CHILDREN, &u);
    return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// One-way latency of waking a sleeping process, as the pipeline's stages
// wake each other (a process-shared futex word, the config's wait
// strategy), pinged at the pipeline's rate: the floor of one hand-off.
Percentiles measureWakeLatency(double rateHz, int pings, shm::WaitStrategy strategy) {
    struct Shared {
        shm::WakeBlock ping, pong;
        std::atomic<std::uint64_t> sentNs{0}, seen{0};
    };
    void* memory = mmap(nullptr, sizeof(Shared), PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
    if (memory == MAP_FAILED) throw Error("rtmsk latency: cannot map shared memory for the wake measurement");
    auto* s = new (memory) Shared{};
    const pid_t child = fork();
    if (child == 0) {
        for (int i = 0; i < pings; ++i) {
            const std::uint32_t want = static_cast<std::uint32_t>(i + 1);
            shm::waitUntil(s->ping, strategy, shm::monotonicNanos() + 2'000'000'000ull,
                           [&] { return s->ping.word.load(std::memory_order_acquire) >= want; });
            s->seen.store(shm::monotonicNanos() - s->sentNs.load(std::memory_order_acquire), std::memory_order_release);
            shm::notify(s->pong);
        }
        _exit(0);
    }
    std::vector<double> oneWay;
    const auto period = std::chrono::nanoseconds(static_cast<std::int64_t>(1e9 / rateHz));
    for (int i = 0; i < pings; ++i) {
        std::this_thread::sleep_for(period);
        s->sentNs.store(shm::monotonicNanos(), std::memory_order_release);
        shm::notify(s->ping);
        const std::uint32_t want = static_cast<std::uint32_t>(i + 1);
        shm::waitUntil(s->pong, strategy, shm::monotonicNanos() + 2'000'000'000ull,
                       [&] { return s->pong.word.load(std::memory_order_acquire) >= want; });
        oneWay.push_back(1e-3 * static_cast<double>(s->seen.load(std::memory_order_acquire)));
    }
    waitpid(child, nullptr, 0);
    munmap(memory, sizeof(Shared));
    return calcPercentiles(oneWay);
}

struct RunResult {
    std::string config;
    double rate = 0;
    pipeline::RunSummary summary;
    std::vector<std::string> spans;
    std::vector<Percentiles> percentiles;  // per span
    std::vector<double> endToEnd;          // us, every frame
    Percentiles wake;                      // the floor's one hop
    Percentiles atReader;                  // us, end to end as the feedback readers took the frames (with readers)
    std::size_t readerFrames = 0;
    int handOffs = 0;
    SolverWork solvers;
    double floorUs = 0;
    double cpuCores = 0;  // the stages' CPU time over the run's wall time: cores kept busy
    std::string layout;
};

void writeHistogram(const std::string& path, const RunResult& r) {
    const Percentiles& e = r.percentiles.back();
    const double top = std::max(1.0, e.p999 * 1.05);
    constexpr int kBins = 60;
    std::vector<int> counts(kBins, 0);
    int beyond = 0;
    for (double v : r.endToEnd) {
        const int b = static_cast<int>(v / top * kBins);
        if (b >= kBins) ++beyond;
        else ++counts[static_cast<std::size_t>(std::max(0, b))];
    }
    const int most = std::max(1, *std::max_element(counts.begin(), counts.end()));
    SvgFigure svg(720, 360, 70, 40, 56, 46);
    const auto us = [](double v) { return text::formatSignificant(v, 3) + " us"; };
    svg.addTitleLine(0, "end-to-end latency, " + r.config + " at " + text::formatSignificant(r.rate, 4) + " Hz");
    svg.addTitleLine(1, "p50 " + us(e.p50) + ", p99 " + us(e.p99) + ", floor " + us(r.floorUs) + "; " + std::to_string(beyond) +
                            " frames beyond the axis (1.05 x p99.9)");
    const double x0 = svg.getPlotLeft(), x1 = svg.getPlotRight(), y0 = svg.getPlotTop() + 44, y1 = svg.getPlotBottom();
    const double bw = (x1 - x0) / kBins;
    std::ostringstream bars;
    for (int b = 0; b < kBins; ++b) {
        const double bh = (y1 - y0) * counts[static_cast<std::size_t>(b)] / most;
        bars << "<rect x=\"" << x0 + b * bw << "\" y=\"" << y1 - bh << "\" width=\"" << bw * 0.9 << "\" height=\"" << bh << "\" fill=\"#4a78b0\"/>\n";
    }
    svg.addRaw(bars.str());
    // The bounds a run is judged by: the floor (one hop's wake-up, what no layout can beat) and p99; p50 between them.
    const auto x = [&](double v) { return x0 + v / top * (x1 - x0); };
    svg.addMarker(x(r.floorUs), "#2a8a2a", "floor " + us(r.floorUs), true);
    svg.addMarker(x(e.p50), "#222222", "p50 " + us(e.p50));
    svg.addMarker(x(e.p99), "#b03030", "p99 " + us(e.p99), true);
    svg.addLine(x0, y1, x1, y1, "black");
    svg.addLine(x0, y0, x0, y1, "black");
    // Ticks at round values: 1, 2 or 5 times a power of ten, about five of them.
    const double raw = top / 5, power = std::pow(10.0, std::floor(std::log10(raw))), step = (raw / power < 1.5 ? 1 : raw / power < 3.5 ? 2 : raw / power < 7.5 ? 5 : 10) * power;
    for (double t = 0; t <= top + 1e-9; t += step) svg.addText(x(t), y1 + 16, text::formatSignificant(t, 6), "black", "middle");
    for (int t = 0; t <= 2; ++t) svg.addText(x0 - 6, y1 - t * (y1 - y0) / 2 + 4, std::to_string(most * t / 2), "black", "end");
    svg.addAxisTitles("end-to-end latency per frame (us)", "frames per bin");
    std::ofstream(path) << svg.finish();
}

// The user's file for one run: its own instance, output folder and rate, its
// paths made absolute (the copy lives in the report folder); everything else
// (pinning, real-time settings, stages) as the user wrote it.
std::string writeRunConfig(const std::string& file, double rate, double seconds, const std::string& instance, const std::string& runDir) {
    const pipeline::PipelineConfig resolved = readConfig(file);
    toml::table t = toml::parse_file(file);
    t.insert_or_assign("instance", instance);
    auto section = [&](const char* name) -> toml::table& {
        if (!t[name].is_table()) t.insert_or_assign(name, toml::table{});
        return *t[name].as_table();
    };
    section("model").insert_or_assign("file", resolved.model.file);
    section("driver").insert_or_assign("plugin", resolved.driver.plugin);
    toml::table options;
    for (const auto& [k, v] : resolved.driver.options) options.insert_or_assign(k, v);
    if (rate > 0) {
        if (!resolved.driver.options.count("rate"))
            throw Error(file + ": --rate needs a driver with a 'rate' option (the synthetic driver); this one runs at its own rate");
        char text[32];
        std::snprintf(text, sizeof text, "%g", rate);
        options.insert_or_assign("rate", std::string(text));
    }
    if (resolved.driver.options.count("duration")) options.insert_or_assign("duration", std::to_string(seconds));
    section("driver").insert_or_assign("options", options);
    if (!resolved.ik.tasksFile.empty()) section("ik").insert_or_assign("tasks", resolved.ik.tasksFile);
    if (!resolved.muscles.reservesFile.empty()) section("muscles").insert_or_assign("reserves", resolved.muscles.reservesFile);
    section("output").insert_or_assign("directory", runDir + "/recording");
    section("output").erase("new_session");
    section("output").insert_or_assign("overwrite", true);  // the report folder is the tool's (an earlier report refused before any run)
    std::filesystem::create_directories(runDir);
    const std::string path = runDir + "/pipeline.toml";
    std::ofstream(path) << t << "\n";
    return path;
}

struct LatencyOptions {
    double seconds = 10;
    int readers = 0;
    std::vector<int> readerCpus;
    std::string report;
    bool keepRecordings = false;
};

RunResult runOnce(const std::string& file, double rate, const LatencyOptions& o, int run) {
    RunResult r;
    r.config = std::filesystem::path(file).stem().string();
    r.rate = rate;
    const std::string runDir = (std::filesystem::path(o.report) / (r.config + "_" + (rate > 0 ? std::to_string(static_cast<int>(rate)) + "hz" : "own_rate"))).string();
    const pipeline::PipelineConfig c = readConfig(writeRunConfig(file, rate, o.seconds, "latency" + std::to_string(getpid()) + "_" + std::to_string(run), runDir));
    const int readers = o.readers;
    const std::vector<int>& readerCpus = o.readerCpus;
    // Feedback readers, as a lab's would be: each takes every frame it can.
    std::atomic<bool> done{false};
    std::vector<std::thread> threads;
    // Each reader's end to end per frame it took (us): the first stamp to its wake-up with the frame in hand.
    std::vector<std::vector<double>> taken(static_cast<std::size_t>(readers));
    for (auto& v : taken) v.reserve(static_cast<std::size_t>((rate > 0 ? rate : 2000) * o.seconds * 1.5) + 1024);
    for (int k = 0; k < readers; ++k)
        threads.emplace_back([&, k] {
            std::vector<double>& mine = taken[static_cast<std::size_t>(k)];
            // Pinned as a lab would pin its feedback process, off the pipeline's cores.
            if (!readerCpus.empty()) {
                cpu_set_t set;
                CPU_ZERO(&set);
                CPU_SET(readerCpus[static_cast<std::size_t>(k) % readerCpus.size()], &set);
                pthread_setaffinity_np(pthread_self(), sizeof set, &set);
            }
            while (!done.load()) {
                try {
                    client::Reader reader(c.instance);
                    while (!done.load()) {
                        const client::Frame* f = reader.waitNext(std::chrono::milliseconds(50));
                        const std::uint64_t now = shm::monotonicNanos();
                        if (!f || (f->flags & pipeline::kEndOfStream) || mine.size() == mine.capacity()) continue;
                        if (const std::uint64_t first = f->getStamp(pipeline::Stamp::Scheduled); first > 0 && now > first) mine.push_back((now - first) * 1e-3);
                    }
                } catch (const std::exception&) {
                    std::this_thread::sleep_for(std::chrono::milliseconds(5));  // not started yet, or gone
                }
            }
        });
    const double cpuBefore = getChildrenCpuSeconds();
    const auto wallStart = std::chrono::steady_clock::now();
    pipeline::RunOptions options;
    options.quiet = true;
    options.seconds = o.seconds;  // whatever the driver: a looped replay or a device never ends by itself
    r.summary = pipeline::runPipeline(c, options);
    r.cpuCores = (getChildrenCpuSeconds() - cpuBefore) / std::chrono::duration<double>(std::chrono::steady_clock::now() - wallStart).count();
    r.layout = c.layout.name;
    r.handOffs = countHandOffs(c);
    done = true;
    for (auto& t : threads) t.join();
    std::vector<double> allTaken;
    for (const auto& v : taken) allTaken.insert(allTaken.end(), v.begin(), v.end());
    r.readerFrames = allTaken.size();
    r.atReader = calcPercentiles(std::move(allTaken));
    const Table t = readTable(c.output.directory + "/latency.sto");
    r.spans = t.labels;
    for (Eigen::Index col = 0; col < t.data.cols(); ++col) {
        std::vector<double> v(t.data.col(col).data(), t.data.col(col).data() + t.data.rows());
        r.percentiles.push_back(calcPercentiles(v));
        if (col + 1 == t.data.cols()) r.endToEnd = v;
    }
    // At its own rate (a replay's speed, a device): the rate the frames came
    // at on this host's clock (not the trial's: a replay at 3.33x speed of a
    // 60 Hz trial runs at 200 Hz).
    if (rate <= 0) r.rate = r.summary.framesPerSecond;
    shm::setSpinBudget(pipeline::getSpinBudgetNs(c, -1, {}));  // the floor's hop waits as an unpinned stage of this file
    r.wake = measureWakeLatency(r.rate > 0 ? r.rate : 200, 400, c.realtime.busySpin ? shm::WaitStrategy::BusySpin : shm::WaitStrategy::SpinThenFutex);
    r.solvers = calcSolverWork(c, t, r.percentiles, r.wake.p50);
    r.floorUs = r.handOffs * r.wake.p50 + r.solvers.getTotal();
    writeHistogram(runDir + "/end_to_end.svg", r);
    // A run's tables are large (every frame of every stage) and the report is what was asked for.
    if (!o.keepRecordings) std::filesystem::remove_all(c.output.directory);
    return r;
}

// What the figures mean for this machine and file, and what to try next.
// The thresholds: within 1.5 x the floor at p50 the hand-offs cost little
// beyond waking a process at all; a p99 beyond 4 x the floor is the
// scheduler's tail (a stage waiting for its CPU), which pinning to isolated
// cores removes.
void printVerdict(const std::vector<RunResult>& results, const std::string& file) {
    std::printf("\nverdict\n");
    bool tail = false, slowMedian = false, dropped = false;
    for (const RunResult& r : results) {
        const Percentiles& e = r.percentiles.back();
        const double p50 = e.p50 / r.floorUs, p99 = e.p99 / r.floorUs;
        std::string what = p50 <= 1.5 ? "the pipeline adds little to the floor" : "the pipeline adds to the floor beyond the wake-ups";
        if (p99 > 4) what += "; the tail (p99) is the scheduler's";
        if (r.summary.dropped || r.summary.lost) what += "; frames were dropped or lost";
        std::printf("  %s at %.4g Hz: end to end p50 %.0f us, p99 %.0f us (%.2f x and %.2f x the floor of %.0f us): %s\n", r.config.c_str(), r.rate,
                    e.p50, e.p99, p50, p99, r.floorUs, what.c_str());
        tail = tail || p99 > 4;
        slowMedian = slowMedian || p50 > 1.5;
        dropped = dropped || r.summary.dropped || r.summary.lost;
    }
    std::printf("next:\n");
    if (dropped)
        std::printf("  - dropped frames: the IK workers did not keep up; add one (ik.workers) or lower the rate. Lost frames: a stage died or "
                    "stalled, and rtmsk run's summary names it\n");
    if (tail)
        std::printf("  - the tail: pin the latency path's stages to isolated cores and keep the recorder and readers off them ([cpus]; "
                    "'rtmsk doctor %s' checks the PC and the file, and says how to isolate cores)\n", file.c_str());
    if (slowMedian)
        std::printf("  - the median: fewer processes on the path (layout.processes = \"fused_with_ik\", the default) or realtime.wait = \"spin\" "
                    "on dedicated cores removes wake-ups\n");
    if (!tail && !slowMedian && !dropped)
        std::printf("  - nothing to fix here: what is left is the IK solve (ik_start_to_ik_end) and this machine's wake-up; compare another "
                    "file with --compare\n");
    if (const std::string clock = getClocksource(); isVirtualMachineClock(clock))
        std::printf("  - this is a virtual machine (clocksource %s): its figures include the hypervisor's; measure on the lab PC itself\n", clock.c_str());
}

// A flag's list ("200,1000" or "200 1000"), each item a number `valid` accepts;
// the first that is not is refused with `expected` saying what was wanted.
template <class Valid>
std::vector<double> parseNumberList(const std::string& list, Valid valid, const std::string& expected) {
    std::vector<double> values;
    std::string spaced = list;
    std::replace(spaced.begin(), spaced.end(), ',', ' ');
    for (const auto& item : text::splitWhitespace(spaced)) {
        double v;
        if (!text::parseDoubleToken(item, v) || !valid(v)) throw Error(expected + "; not '" + item + "'");
        values.push_back(v);
    }
    return values;
}

}  // namespace

int runLatency(const Flags& flags) {
    const std::string file = flags.getOperand(0);
    const std::vector<double> rates =
        flags.has("rate") ? parseNumberList(flags.get("rate"), [](double v) { return v > 0 && v <= 100000; }, "--rate takes rates in Hz, e.g. 200,1000,2000")
                          : std::vector<double>{0};
    LatencyOptions o;
    if (flags.has("seconds")) o.seconds = getNumber(flags, "seconds", 0.1, 86400);
    double readersValue = 0;
    if (flags.has("readers") && (!text::parseDoubleToken(flags.get("readers"), readersValue) || readersValue < 0 || readersValue > 64))
        throw Error("--readers needs a count from 0 to 64");
    o.readers = static_cast<int>(readersValue);
    std::vector<int>& readerCpus = o.readerCpus;
    if (flags.has("reader-cpus")) {
        const long cores = sysconf(_SC_NPROCESSORS_ONLN);
        for (double v : parseNumberList(flags.get("reader-cpus"), [&](double c) { return c >= 0 && c == static_cast<int>(c) && c < static_cast<double>(cores); },
                                        "--reader-cpus takes CPU numbers of this machine (0-" + std::to_string(cores - 1) + "), e.g. 0,1"))
            readerCpus.push_back(static_cast<int>(v));
        if (o.readers == 0) throw Error("--reader-cpus pins the readers: give --readers N too");
    }
    o.report = std::filesystem::absolute(flags.get("report", "rtmsk-latency")).string();
    o.keepRecordings = flags.has("keep-recordings");
    const std::string& report = o.report;
    if (std::filesystem::exists(report + "/latency.csv") && !flags.has("overwrite"))
        throw Error(report + " holds an earlier latency report: choose another --report, or replace it with --overwrite");
    std::vector<std::string> files{file};
    if (flags.has("compare")) files.push_back(flags.get("compare"));

    std::vector<RunResult> results;
    int run = 0;
    for (double rate : rates)
        for (const auto& f : files) {  // interleaved: each rate, every file in turn, so drift hits all alike
            std::fprintf(stderr, "rtmsk latency: %s at %s, %g s, %d reader(s)%s\n", f.c_str(),
                         rate > 0 ? (std::to_string(static_cast<int>(rate)) + " Hz").c_str() : "its own rate", o.seconds, o.readers,
                         readerCpus.empty() ? "" : (", pinned to CPUs " + flags.get("reader-cpus")).c_str());
            results.push_back(runOnce(f, rate, o, run++));
        }

    std::filesystem::create_directories(report);
    std::ofstream csv(report + "/latency.csv");
    csv << "config,rate_hz,span,p50_us,p99_us,p999_us,max_us\n";
    for (const RunResult& r : results) {
        std::printf("\n%s at %.4g Hz (layout %s): acquired %llu, dropped %llu, lost %llu, recorded %llu; stages' CPU %.2f cores\n", r.config.c_str(),
                    r.rate, r.layout.c_str(), static_cast<unsigned long long>(r.summary.acquired), static_cast<unsigned long long>(r.summary.dropped),
                    static_cast<unsigned long long>(r.summary.lost), static_cast<unsigned long long>(r.summary.recorded), r.cpuCores);
        std::printf("  %-34s %9s %9s %9s %9s\n", "span (us)", "p50", "p99", "p99.9", "max");
        for (std::size_t k = 0; k < r.spans.size(); ++k) {
            const Percentiles& p = r.percentiles[k];
            std::printf("  %-34s %9.1f %9.1f %9.1f %9.1f\n", r.spans[k].c_str(), p.p50, p.p99, p.p999, p.max);
            csv << r.config << "," << r.rate << "," << r.spans[k] << "," << p.p50 << "," << p.p99 << "," << p.p999 << "," << p.max << "\n";
        }
        const Percentiles& e = r.percentiles.back();
        char solvers[160];
        std::snprintf(solvers, sizeof solvers, "the IK solve %.1f us", r.solvers.ikUs);
        if (r.solvers.musclesUs > 0)
            std::snprintf(solvers + std::strlen(solvers), sizeof solvers - std::strlen(solvers), " + static optimisation %.1f us", r.solvers.musclesUs);
        if (r.solvers.reactionsUs > 0)
            std::snprintf(solvers + std::strlen(solvers), sizeof solvers - std::strlen(solvers), " + joint reactions %.1f us", r.solvers.reactionsUs);
        std::printf(
            "  floor: %d hand-off%s x %.1f us (a sleeping process woken at this rate, p50) + %s = %.1f us; "
            "end-to-end p50 is %.2f x the floor, p99 %.2f x\n",
            r.handOffs, r.handOffs == 1 ? "" : "s", r.wake.p50, solvers, r.floorUs, e.p50 / r.floorUs, e.p99 / r.floorUs);
        if (r.readerFrames > 0) {
            // The readers' floor: the pipeline's, and one hand-off more (theirs).
            const double readerFloor = r.floorUs + r.wake.p50;
            std::printf("  at the readers (the first stamp to a feedback reader's wake-up with the frame, %zu frames): p50 %.1f us, p99 %.1f us, "
                        "p99.9 %.1f us, max %.1f us; p50 %.2f x the floor with the reader's hand-off (%.1f us)\n",
                        r.readerFrames, r.atReader.p50, r.atReader.p99, r.atReader.p999, r.atReader.max, r.atReader.p50 / readerFloor, readerFloor);
            csv << r.config << "," << r.rate << ",reader_end_to_end_us," << r.atReader.p50 << "," << r.atReader.p99 << "," << r.atReader.p999 << ","
                << r.atReader.max << "\n";
        }
        csv << r.config << "," << r.rate << ",wake_one_hop," << r.wake.p50 << "," << r.wake.p99 << "," << r.wake.p999 << "," << r.wake.max << "\n";
        csv << r.config << "," << r.rate << ",floor," << r.floorUs << ",,,\n";
        csv << r.config << "," << r.rate << ",cpu_cores," << r.cpuCores << ",,,\n";
    }
    printVerdict(results, file);
    std::printf("\nwrote %s/latency.csv and an end_to_end.svg per run under %s%s\n", report.c_str(), report.c_str(),
                o.keepRecordings ? ", with each run's recording" : "");
    return 0;
}

}  // namespace rtmsk::cli
