// rtmsk top [instance] [--once]: a live view of a running pipeline, read from
// its shared memory through read-only mappings (it cannot disturb it): stage
// rates, ring fill, dropped and lost frames, latency percentiles.
#include <dirent.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "cli.hpp"
#include "rtmsk/reader.hpp"
#include "common/error.hpp"
#include "pipeline/channels.hpp"
#include "pipeline/config.hpp"
#include "pipeline/registry.hpp"
#include "pipeline/stats.hpp"
#include "shm/latest_value.hpp"
#include "shm/spsc_ring.hpp"
#include "shm/work_queue.hpp"

namespace rtmsk::cli {

namespace {

using namespace rtmsk::shm;
using namespace rtmsk::pipeline;

// Instances and their stage-stats channels, from the segment names in /dev/shm.
std::map<std::string, std::vector<std::string>> findInstances() {
    std::map<std::string, std::vector<std::string>> out;
    if (DIR* d = opendir("/dev/shm")) {
        while (dirent* e = readdir(d)) {
            const std::string n = e->d_name;
            if (n.rfind("rtmsk.", 0) != 0) continue;
            const auto dot = n.find('.', 6);
            if (dot == std::string::npos) continue;
            const std::string instance = n.substr(6, dot - 6), channel = n.substr(dot + 1);
            if (channel.rfind("stats-", 0) == 0) out[instance].push_back(channel.substr(6));
        }
        closedir(d);
    }
    return out;
}

template <class Control>
const Control& controlOf(const Segment& s) {
    return *static_cast<const Control*>(s.getPayload());
}

// [joint_reactions]: the newest frame's reactions (the force's size and
// components in each reaction's frame) and knee contacts, through a
// read-only feedback reader (it cannot slow the pipeline either).
void printLatestReactions(const std::string& instance, std::optional<client::Reader>& reader) {
    try {
        if (!reader) reader.emplace(instance);
        const client::Frame* f = reader->pollLatest();
        if (!f) f = reader->waitNext(std::chrono::milliseconds(200));
        if (!f || (f->flags & kEndOfStream)) return;
        const client::Labels& l = reader->getLabels();
        const double *reactions = reader->getLayout().get(*f, Field::Reactions), *contacts = reader->getLayout().get(*f, Field::Contacts);
        std::printf("\n  joint reactions at t = %.3f s (the newest frame)%s\n    %-38s %7s %7s %7s %7s\n", f->time,
                    f->flags & (kInvalidPose | kStaticOptimizationFailed) ? ": no pose or static optimisation failed, n/a" : "", "", "|F| N",
                    "Fx", "Fy", "Fz");
        for (std::size_t r = 0; r < l.reactions.size(); ++r) {
            const double* v = reactions + 9 * r;
            std::printf("    %-38s %7.0f %7.0f %7.0f %7.0f\n", l.reactions[r].c_str(), std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]), v[0], v[1], v[2]);
        }
        for (std::size_t k = 0; k + 1 < l.contacts.size(); k += 2)
            std::printf("    knee contact %-25s medial %6.0f N  lateral %6.0f N\n", l.contacts[k].substr(0, l.contacts[k].rfind('_')).c_str(), contacts[k],
                        contacts[k + 1]);
    } catch (const std::exception& e) {
        std::printf("\n  joint reactions: unavailable (%s)\n", e.what());
        reader.reset();
    }
}

// [gait] / loads.source = "predicted": each foot's state in the newest frame,
// and its predicted vertical force (doc/kinetics.md). Nothing without them.
void printLatestGait(const std::string& instance, std::optional<client::Reader>& reader) {
    try {
        if (!reader) reader.emplace(instance);
        const client::Labels& l = reader->getLabels();
        if (l.feet.empty()) return;
        const client::Frame* f = reader->pollLatest();
        if (!f) f = reader->waitNext(std::chrono::milliseconds(200));
        if (!f || (f->flags & kEndOfStream)) return;
        const double *g = reader->getLayout().get(*f, Field::Gait), *loads = reader->getLayout().get(*f, Field::FootLoads);
        bool anyPredicted = false;
        for (std::size_t s = 0; s < l.feet.size(); ++s) anyPredicted = anyPredicted || g[3 * s + 2] > 0;
        std::printf("\n  gait at t = %.3f s%s\n", f->time, anyPredicted ? " (loads predicted from the kinematics where a foot says so)" : "");
        for (std::size_t s = 0; s < l.feet.size(); ++s) {
            const double stance = g[3 * s], since = g[3 * s + 1];
            char state[64] = "not yet known (no event seen)", load[48] = "";
            if (stance >= 0) std::snprintf(state, sizeof state, "%s, %.2f s since its last event", stance > 0.5 ? "stance" : "swing ", since);
            if (g[3 * s + 2] && std::isfinite(loads[9 * s + 1])) std::snprintf(load, sizeof load, "; predicted force y %6.0f N", loads[9 * s + 1]);
            std::printf("    %-6s %s%s\n", l.feet[s].c_str(), state, load);
        }
    } catch (const std::exception& e) {
        std::printf("\n  gait: unavailable (%s)\n", e.what());
        reader.reset();
    }
}

}  // namespace

int runTop(const Flags& flags) {
    std::string instance = flags.getOperand(0);
    const bool once = flags.has("once");
    // A pipeline just started (rtmsk run ... &) may not be up yet: --wait gives it that long.
    const double waitSeconds = flags.has("wait") ? getNumber(flags, "wait") : 0;
    auto instances = findInstances();
    std::string names;
    for (const auto& [k, v] : instances) names += " " + k;
    if (instance.empty()) {
        for (const double until = monotonicNanos() * 1e-9 + waitSeconds; instances.empty() && monotonicNanos() * 1e-9 < until;) {
            usleep(100000);
            instances = findInstances();
        }
        names.clear();
        for (const auto& [k, v] : instances) names += " " + k;
        if (instances.empty()) throw Error("no pipeline is running (no /dev/shm/rtmsk.*.stats-* segments)");
        // The default instance, every reader's, when it is one of them.
        if (instances.size() > 1 && !instances.count(kDefaultInstance))
            throw Error("several pipelines are running; name one (rtmsk top <instance>):" + names);
        instance = instances.size() > 1 ? kDefaultInstance : instances.begin()->first;
        if (instances.size() > 1) std::fprintf(stderr, "rtmsk top: pipelines running:%s; showing '%s' (rtmsk top <instance> for another)\n", names.c_str(), instance.c_str());
    }
    for (const double until = monotonicNanos() * 1e-9 + waitSeconds; !instances.count(instance) && monotonicNanos() * 1e-9 < until;) {
        usleep(100000);
        instances = findInstances();
    }
    if (!instances.count(instance))
        throw Error("no pipeline named '" + instance + "' is running" + (names.empty() ? std::string() : " (running:" + names + ")"));
    std::vector<std::string> stages = instances[instance];
    // Pipeline order (the registry's), not directory order.
    auto rank = [](const std::string& s) {
        const auto& registry = getStageRegistry();
        for (std::size_t i = 0; i < registry.size(); ++i)
            if (s.rfind(registry[i].role, 0) == 0) return static_cast<int>(i);
        return static_cast<int>(registry.size());
    };
    std::sort(stages.begin(), stages.end(), [&](const std::string& a, const std::string& b) {
        return rank(a) != rank(b) ? rank(a) < rank(b) : a < b;
    });
    std::map<std::string, StageStats> previous;
    double previousTime = 0;
    std::optional<client::Reader> reactionsReader;  // [joint_reactions]: the latest frame's loads
    std::optional<client::Reader> gaitReader;       // [gait]: the latest frame's feet
    for (int round = 0;; ++round) {
        const double now = monotonicNanos() * 1e-9;
        std::map<std::string, StageStats> current;
        for (const auto& st : stages) {
            try {
                auto slot = LatestValue<StageStats>::attach(instance, "stats-" + st, Access::ReadOnly);
                slot.read(current[st]);
            } catch (const std::exception&) {
                if (round > 0) {
                    std::printf("pipeline '%s' has stopped\n", instance.c_str());
                    return 0;
                }
                throw;
            }
        }
        if (once && round == 0) {  // rates need two samples
            previous = current;
            previousTime = now;
            usleep(500000);
            continue;
        }
        if (!once) std::printf("\033[H\033[J");
        // The process column shows the layout: stages of one chain (layout.processes) share a pid.
        std::printf("rtmsk top — pipeline '%s'\n\n  %-15s %10s %10s %10s %8s %8s %8s %10s\n", instance.c_str(), "stage", "frames in", "frames out",
                    "rate /s", "dropped", "lost", "process", "heartbeat");
        const std::uint64_t nowNs = monotonicNanos();
        for (const auto& st : stages) {
            const StageStats& s = current[st];
            // The recorder hands nothing on: its rate is what it records, and it has no "frames out".
            const bool sink = st == "recorder";
            const auto passed = [&](const StageStats& t) { return sink ? t.framesIn : t.framesOut; };
            const double rate = round > 0 && now > previousTime ? (passed(s) - passed(previous[st])) / (now - previousTime) : 0.0;
            // A stage reports at least every 100 ms while it runs: older than a second is a stall (a hung driver read, a frozen worker).
            const double ageMs = s.heartbeatNs && nowNs > s.heartbeatNs ? (nowNs - s.heartbeatNs) * 1e-6 : 0.0;
            const char* state = s.done ? "  (done)" : ageMs > 1000 ? "  STALLED" : "";
            const std::string out = sink ? "-" : std::to_string(s.framesOut);
            std::printf("  %-15s %10llu %10s %10.0f %8llu %8llu %8llu %7.0f ms%s\n", st.c_str(), (unsigned long long)s.framesIn, out.c_str(), rate,
                        (unsigned long long)s.dropped, (unsigned long long)s.lost, (unsigned long long)s.pid, ageMs, state);
        }
        // Ring fill, read from the channels' control blocks through read-only mappings.
        std::printf("\n  ring fill:");
        for (const ChannelSpec& ch : kChannels) {
            if (ch.perWorker || (ch.kind != ChannelKind::WorkQueue && ch.kind != ChannelKind::Spsc)) continue;
            // The supervisor creates every channel of a run before it starts; one
            // that does not exist is not this run's (without [muscles]: the dynamics ring).
            if (!std::filesystem::exists("/dev/shm" + Segment::nameFor(instance, ch.name))) continue;
            try {
                const Segment seg = Segment::attachUnchecked(instance, ch.name, ch.kind, Access::ReadOnly);
                const std::uint64_t fill = ch.kind == ChannelKind::WorkQueue
                                               ? controlOf<WorkQueue<FrameHeader>::Control>(seg).enqueuePos.load() -
                                                     controlOf<WorkQueue<FrameHeader>::Control>(seg).dequeuePos.load()
                                               : controlOf<SpscRing<FrameHeader>::Control>(seg).head.load() -
                                                     controlOf<SpscRing<FrameHeader>::Control>(seg).tail.load();
                std::printf(" %s %llu/%u", ch.name, (unsigned long long)fill, seg.getHeader().geometry.capacity);
            } catch (const std::exception& e) {
                std::printf("  %s (unavailable: %s)", ch.name, e.what());
            }
        }
        if (current.count("recorder")) {
            const StageStats& r = current["recorder"];
            std::uint64_t invalid = 0;
            for (const auto& st : stages) invalid += current[st].invalidPoses;
            // The recorder publishes these every 64 frames: before that there is nothing to show.
            constexpr std::uint64_t kPublished = 64;
            if (r.framesIn < kPublished) {
                std::printf("\n\n  marker RMS error and latency: after the first %llu frames recorded\n", (unsigned long long)kPublished);
                std::fflush(stdout);
                if (once) return 0;
                previous = current;
                previousTime = now;
                usleep(1000000);
                continue;
            }
            char rms[32] = "n/a (no valid frame)";
            if (r.markerRmsNm != kNoMarkerRms) std::snprintf(rms, sizeof rms, "%.1f mm", r.markerRmsNm * 1e-6);
            std::printf("\n\n  marker RMS error %s (valid frames among the last 64 recorded); frames without a pose %llu\n", rms,
                        (unsigned long long)invalid);
            std::printf("\n  latency (us)                          p50      p99    p99.9      max\n");
            // A span that is always 0 in this run (scheduled_to_arrived for a
            // file, id_done_to_muscles_done without muscles) is named, not tabled.
            std::string zero;
            for (std::uint32_t k = 0; k < kNumSpans; ++k) {
                if (r.max[k] == 0) {
                    zero += std::string(zero.empty() ? "" : ", ") + getSpanName(k);
                    continue;
                }
                std::printf("  %-32s %8.1f %8.1f %8.1f %8.1f\n", getSpanName(k), r.p50[k] / 1e3, r.p99[k] / 1e3, r.p999[k] / 1e3, r.max[k] / 1e3);
            }
            if (!zero.empty()) std::printf("  (always 0 in this run: %s)\n", zero.c_str());
            if (current.count("joint_reactions")) printLatestReactions(instance, reactionsReader);
            printLatestGait(instance, gaitReader);
        }
        std::fflush(stdout);
        if (once) return 0;
        previous = current;
        previousTime = now;
        usleep(once ? 500000 : 1000000);
    }
}

}  // namespace rtmsk::cli
