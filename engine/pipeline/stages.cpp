#include "stages.hpp"

#include <signal.h>
#include <sys/mman.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <vector>

#include "core/error.hpp"
#include "core/filters.hpp"
#include "core/ik_setup.hpp"
#include "core/ik_trial.hpp"
#include "core/inverse_dynamics.hpp"
#include "core/osim_loader.hpp"
#include "driver_host.hpp"
#include "frames.hpp"
#include "shm/broadcast_ring.hpp"
#include "shm/latency_histogram.hpp"
#include "shm/latest_value.hpp"
#include "shm/spsc_ring.hpp"
#include "shm/work_queue.hpp"

namespace rtmsk::pipeline {

using namespace rtmsk::shm;

std::string ikChannel(int worker) { return "ik" + std::to_string(worker); }
std::string statsChannel(const std::string& role, int index) {
    return "stats-" + role + (index >= 0 ? std::to_string(index) : std::string());
}

namespace {

std::atomic<bool> gStop{false};
void onTerm(int) { gStop.store(true); }

constexpr std::uint64_t kPollNs = 50'000'000;  // waits wake at least this often to check for shutdown
std::uint64_t soon() { return monotonicNanos() + kPollNs; }
// How a stage on the latency path waits for its next frame or a free slot.
WaitStrategy hotWait(const PipelineConfig& c) { return c.busySpin ? WaitStrategy::BusySpin : WaitStrategy::SpinThenFutex; }

// Counters, published so the supervisor and `rtmsk top` can see them.
class Stats {
public:
    Stats(const PipelineConfig& c, const std::string& role, int index)
        : slot_(LatestValue<StageStats>::attach(c.instance, statsChannel(role, index), Access::ReadWrite)) {
        slot_.read(s_);  // a restarted worker continues its predecessor's counts
    }
    StageStats& upd() { return s_; }
    void publish() {
        s_.heartbeatNs = monotonicNanos();
        slot_.write(s_);
    }
    // One frame in and out of a one-to-one stage; true at the end of the stream.
    bool countPassedOn(bool end) {
        ++s_.framesIn;
        ++s_.framesOut;
        if (!end && (s_.framesOut & 15) == 0) publish();
        return end;
    }
    int finish() {
        s_.done = 1;
        publish();
        return 0;
    }

private:
    LatestValue<StageStats> slot_;
    StageStats s_{};
};

Model loadModel(const PipelineConfig& c) { return loadOsimModel(c.modelFile); }

// The binding of driver markers to the model's IK tasks, identical in acquisition and workers.
IkTrialBinding bindMarkers(const PipelineConfig& c, const Model& model, const std::vector<std::string>& names) {
    MarkerTrajectories m;
    m.sourceFile = "driver " + c.driverPlugin;
    m.names = names;
    IkTrialOptions o;
    if (!c.ikTasksFile.empty()) o.tasks = readIkTaskSet(c.ikTasksFile);
    IkTrialBinding b = bindIkTrial(model, m, o);
    if (b.markerTasks.size() > static_cast<std::size_t>(kMaxMarkers)) throw Error("more than " + std::to_string(kMaxMarkers) + " marker tasks");
    return b;
}

int acquisition(const PipelineConfig& c) {
    plugins::DriverHost driver(c.driverPlugin);
    for (const auto& [k, v] : c.driverOptions) driver.configure(k, v);
    const rtmsk_driver_info& info = driver.start();
    const std::vector<std::string> names = driver.getMarkerNames();
    const Model model = loadModel(c);
    const IkTrialBinding bind = bindMarkers(c, model, names);  // refuses a marker set that does not match the model
    if (info.num_plates > kMaxPlates) throw Error("driver reports " + std::to_string(info.num_plates) + " plates, at most " + std::to_string(kMaxPlates));
    if (info.num_plates > 0 && c.plateBodies.size() != info.num_plates)
        throw Error("the driver reports " + std::to_string(info.num_plates) + " force plates but loads.bodies names " +
                    std::to_string(c.plateBodies.size()) + " bodies");
    {
        auto set = LatestValue<MarkerSet>::attach(c.instance, "markerset", Access::ReadWrite);
        MarkerSet ms{};
        ms.count = static_cast<std::uint32_t>(names.size());
        for (std::size_t i = 0; i < names.size() && i < static_cast<std::size_t>(kMaxMarkers); ++i)
            std::snprintf(ms.names[i], sizeof ms.names[i], "%s", names[i].c_str());
        set.write(ms);
    }
    auto queue = WorkQueue<MarkerFrame>::attach(c.instance, "markers");
    Stats stats(c, "acquisition", -1);
    std::uint64_t sequence = 0;
    rtmsk_driver_sample sample{};
    while (!gStop.load()) {
        const int rc = driver.read(sample, static_cast<std::int64_t>(kPollNs));
        if (rc == RTMSK_READ_END) break;
        if (rc != RTMSK_READ_SAMPLE) continue;
        const std::uint64_t now = monotonicNanos();
        ++stats.upd().framesIn;
        // The one place frames are dropped: when IK cannot keep up, the newest
        // frame is not queued (latency stays bounded) and is counted.
        MarkerFrame* f = queue.tryClaim();
        if (!f) {
            ++stats.upd().dropped;
        } else {
            f->sequence = sequence++;
            f->flags = 0;
            f->time = sample.device_time_s;
            f->t = StageTimes{};
            f->t.acquired = now;
            for (std::size_t i = 0; i < bind.markerTasks.size(); ++i)
                for (int a = 0; a < 3; ++a) f->markers[3 * i + static_cast<std::size_t>(a)] = sample.markers[3 * bind.trcMarker[i] + a];
            for (std::uint32_t k = 0; k < 9 * info.num_plates; ++k) f->plates[k] = sample.plates[k];
            queue.publish();
            ++stats.upd().framesOut;
        }
        if ((stats.upd().framesIn & 15) == 0) stats.publish();
    }
    driver.stop();
    // One end-of-stream frame per worker: each worker stops after taking one.
    for (int w = 0; w < c.ikWorkers; ++w) {
        MarkerFrame* f = nullptr;
        while (!(f = queue.claim(hotWait(c), soon()))) {
        }
        f->flags = kEndOfStream;
        f->sequence = sequence;
        queue.publish();
    }
    stats.upd().lost = queue.getReclaimed();
    stats.upd().done = 1;
    stats.publish();
    return 0;
}

int ikWorker(const PipelineConfig& c, int index) {
    const Model model = loadModel(c);
    auto markerSet = LatestValue<MarkerSet>::attach(c.instance, "markerset", Access::ReadOnly);
    MarkerSet ms{};
    while (markerSet.readNewer(ms, 0, WaitStrategy::Blocking, soon()) == 0)
        if (gStop.load()) return 0;
    std::vector<std::string> names;
    for (std::uint32_t i = 0; i < ms.count; ++i) names.emplace_back(ms.names[i]);
    const IkTrialBinding bind = bindMarkers(c, model, names);
    IkSettings settings;
    settings.accuracy = c.ikAccuracy;
    const IkProblem problem(model, bind.markerTasks, bind.coordinateTasks, settings);
    IkWorkspace ws(problem);
    Eigen::Matrix3Xd obs(3, static_cast<Eigen::Index>(bind.markerTasks.size()));
    Eigen::VectorXd targets(static_cast<Eigen::Index>(bind.coordinateTasks.size()));
    for (std::size_t j = 0; j < bind.coordinateTasks.size(); ++j) targets[static_cast<Eigen::Index>(j)] = model.coordinates[bind.coordinateTasks[j].coordinate].defaultValue;
    auto queue = WorkQueue<MarkerFrame>::attach(c.instance, "markers");
    auto out = SpscRing<IkFrame>::attach(c.instance, ikChannel(index));
    Stats stats(c, "ik", index);
    const int nq = model.getNumCoordinates();
    for (;;) {
        const auto taken = queue.take(hotWait(c), soon());
        if (!taken.frame) {
            if (gStop.load()) return 0;
            stats.publish();
            continue;
        }
        const MarkerFrame& in = *taken.frame;
        IkFrame* f = nullptr;
        while (!(f = out.claim(hotWait(c), soon()))) {
        }
        f->sequence = in.sequence;
        f->flags = in.flags;
        f->worker = index;
        f->time = in.time;
        f->t = in.t;
        if (!(in.flags & kEndOfStream)) {
            f->t.ikStart = monotonicNanos();
            for (Eigen::Index i = 0; i < obs.cols(); ++i) obs.col(i) = Eigen::Map<const Eigen::Vector3d>(in.markers + 3 * i);
            const IkFrameResult& r = solveIkFrame(problem, ws, obs, targets);
            for (int q = 0; q < nq; ++q) f->q[q] = r.q[q];
            f->rmsError = r.rmsError;
            f->maxError = r.maxError;
            f->converged = r.converged;
            f->iterations = static_cast<std::uint32_t>(r.iterations);
            for (int k = 0; k < 9 * kMaxPlates; ++k) f->plates[k] = in.plates[k];
            f->t.ikEnd = monotonicNanos();
        }
        const bool end = in.flags & kEndOfStream;
        // Publish before giving the queue slot back: a worker killed in between
        // leaves its frame either delivered or still owned (reclaimed, counted).
        out.publish();
        queue.finish(taken);
        ++stats.upd().framesIn;
        ++stats.upd().framesOut;
        if (end) {
            stats.upd().done = 1;
            stats.publish();
            return 0;
        }
        if ((stats.upd().framesOut & 15) == 0) stats.publish();
    }
}

int sequencer(const PipelineConfig& c) {
    std::vector<SpscRing<IkFrame>> in;
    for (int w = 0; w < c.ikWorkers; ++w) in.push_back(SpscRing<IkFrame>::attach(c.instance, ikChannel(w)));
    auto out = SpscRing<IkFrame>::attach(c.instance, "sequenced");
    Stats stats(c, "sequencer", -1);
    std::uint64_t next = 0, missingSince = 0;
    std::vector<char> ended(static_cast<std::size_t>(c.ikWorkers), 0);
    int endedCount = 0;
    const auto waitNs = static_cast<std::uint64_t>(c.sequencerWaitMs * 1e6);
    auto forward = [&](const IkFrame& f) {
        IkFrame* o = nullptr;
        while (!(o = out.claim(hotWait(c), soon()))) {
        }
        *o = f;
        o->t.sequenced = monotonicNanos();
        out.publish();
        ++stats.upd().framesOut;
    };
    while (endedCount < c.ikWorkers) {
        bool progressed = false, anyMayHoldNext = false;
        for (int w = 0; w < c.ikWorkers; ++w) {
            const IkFrame* f = in[static_cast<std::size_t>(w)].tryPeek();
            if (!f) {
                if (!ended[static_cast<std::size_t>(w)]) anyMayHoldNext = true;
                continue;
            }
            if (f->flags & kEndOfStream) {
                if (!ended[static_cast<std::size_t>(w)]) ended[static_cast<std::size_t>(w)] = 1, ++endedCount;
                in[static_cast<std::size_t>(w)].release();
                progressed = true;
                continue;
            }
            if (f->sequence < next) {  // already declared lost: too late
                in[static_cast<std::size_t>(w)].release();
                ++stats.upd().framesIn;
                progressed = true;
                continue;
            }
            if (f->sequence == next) {
                ++stats.upd().framesIn;
                forward(*f);
                in[static_cast<std::size_t>(w)].release();
                ++next;
                missingSince = 0;
                progressed = true;
            }
            // f->sequence > next: this worker cannot deliver `next` any more.
        }
        if (progressed) continue;
        // `next` is missing. If some worker may still deliver it, wait (bounded).
        bool anyAhead = false;
        for (auto& r : in)
            if (const IkFrame* f = r.tryPeek(); f && !(f->flags & kEndOfStream) && f->sequence > next) anyAhead = true;
        if (anyAhead) {
            const std::uint64_t now = monotonicNanos();
            if (!missingSince) missingSince = now;
            if (!anyMayHoldNext || now - missingSince > waitNs) {
                ++stats.upd().lost;  // declared lost, counted, never silently skipped
                ++next;
                missingSince = 0;
                continue;
            }
        }
        cpuRelax();
        if ((stats.upd().framesOut & 63) == 0) stats.publish();
        // Several input rings cannot share one futex; nap briefly instead of burning a core.
        const timespec nap{0, 20000};
        nanosleep(&nap, nullptr);
    }
    IkFrame end{};
    end.flags = kEndOfStream;
    end.sequence = next;
    forward(end);
    stats.upd().done = 1;
    stats.publish();
    return 0;
}

int filterStage(const PipelineConfig& c) {
    const Model model = loadModel(c);
    const int nq = model.getNumCoordinates();
    auto in = SpscRing<IkFrame>::attach(c.instance, "sequenced");
    auto out = SpscRing<OutputFrame>::attach(c.instance, "filtered");
    Stats stats(c, "filter", -1);
    RealtimeLowpass qFilter(nq, c.cutoffHz), loadFilter(6 * kMaxPlates, c.cutoffHz);
    Eigen::VectorXd q(nq), loads(6 * kMaxPlates);
    double lastTime = 0;
    for (;;) {
        const IkFrame* f = in.peek(hotWait(c), soon());
        if (!f) continue;
        OutputFrame* o = nullptr;
        while (!(o = out.claim(hotWait(c), soon()))) {
        }
        o->sequence = f->sequence;
        o->flags = f->flags;
        o->time = f->time;
        o->t = f->t;
        o->converged = f->converged;
        const bool end = f->flags & kEndOfStream;
        if (!end) {
            for (int i = 0; i < nq; ++i) q[i] = o->qIk[i] = f->q[i];
            // Plates filtered as force and moment about the ground origin: smooth
            // even when the centre of pressure is undefined (foot off the plate).
            for (int p = 0; p < kMaxPlates; ++p) {
                const Eigen::Vector3d F(f->plates + 9 * p), P(f->plates + 9 * p + 3), T(f->plates + 9 * p + 6);
                loads.segment<3>(6 * p) = F;
                loads.segment<3>(6 * p + 3) = P.cross(F) + T;
            }
            if (!qFilter.isStarted()) {
                qFilter.reset(q);
                loadFilter.reset(loads);
            } else {
                qFilter.update(f->time - lastTime, q);
                loadFilter.update(f->time - lastTime, loads);
            }
            lastTime = f->time;
            for (int i = 0; i < nq; ++i) {
                o->q[i] = qFilter.getValue()[i];
                o->qd[i] = qFilter.getRate()[i];
                o->qdd[i] = qFilter.getAcceleration()[i];
            }
            for (int k = 0; k < 6 * kMaxPlates; ++k) o->plates[k] = loadFilter.getValue()[k];
            o->t.filtered = monotonicNanos();
        }
        in.release();
        out.publish();
        if (stats.countPassedOn(end)) break;
    }
    return stats.finish();
}

int dynamicsStage(const PipelineConfig& c) {
    const Model model = loadModel(c);
    std::vector<int> plateBody;
    for (const auto& b : c.plateBodies) {
        const int idx = model.findBody(b);
        if (idx < 0) throw Error(c.file + ": 'loads.bodies': the model has no body '" + b + "'");
        plateBody.push_back(idx);
    }
    InverseDynamicsSolver id(model);
    const int nq = model.getNumCoordinates();
    auto in = SpscRing<OutputFrame>::attach(c.instance, "filtered");
    auto out = BroadcastRing<OutputFrame>::attachWriter(c.instance, "output");
    Stats stats(c, "dynamics", -1);
    Eigen::VectorXd q(nq), qd(nq), qdd(nq), tau(nq);
    std::vector<AppliedLoad> loads(plateBody.size());
    for (;;) {
        const OutputFrame* f = in.peek(hotWait(c), soon());
        if (!f) continue;
        OutputFrame& o = out.claim();  // the broadcast writer never waits for its readers
        o = *f;
        const bool end = f->flags & kEndOfStream;
        if (!end) {
            for (int i = 0; i < nq; ++i) q[i] = f->q[i], qd[i] = f->qd[i], qdd[i] = f->qdd[i];
            for (std::size_t p = 0; p < plateBody.size(); ++p)
                loads[p] = makePlateLoad(plateBody[p], Eigen::Vector3d::Zero(), Eigen::Vector3d(f->plates + 6 * p),
                                         Eigen::Vector3d(f->plates + 6 * p + 3));
            id.calcGeneralizedForces(q, qd, qdd, loads, tau);
            for (int i = 0; i < nq; ++i) o.tau[i] = tau[i];
            const std::vector<JointLoad>& joints = id.getJointLoads();
            for (std::size_t j = 0; j < joints.size(); ++j)
                for (int a = 0; a < 3; ++a) {
                    o.jointMoment[3 * j + static_cast<std::size_t>(a)] = joints[j].momentInChild[a];
                    o.jointCenter[3 * j + static_cast<std::size_t>(a)] = joints[j].centerInGround[a];
                }
            o.t.idDone = monotonicNanos();
        }
        out.publish();
        in.release();
        if (stats.countPassedOn(end)) break;
    }
    return stats.finish();
}

// Appends rows as they come (so a crash loses nothing already recorded) and
// writes the OpenSim header once the row count is known.
class StreamingTable {
public:
    StreamingTable(std::string path, std::string title, std::vector<std::string> labels, bool inDegrees)
        : path_(std::move(path)), title_(std::move(title)), labels_(std::move(labels)), inDegrees_(inDegrees) {
        rows_ = std::fopen((path_ + ".partial").c_str(), "w");
        if (!rows_) throw Error(path_ + ".partial: cannot write");
    }
    void append(double time, const double* values, const std::vector<double>& scale) {
        // Full precision, so files can be compared with offline runs to rounding.
        std::fprintf(rows_, "%.17g", time);
        for (std::size_t i = 0; i < labels_.size(); ++i) std::fprintf(rows_, "\t%.17g", values[i] * scale[i]);
        std::fprintf(rows_, "\n");
        ++count_;
        if ((count_ & 63) == 0) std::fflush(rows_);
    }
    void finish() {
        std::fclose(rows_);
        std::FILE* out = std::fopen(path_.c_str(), "w");
        if (!out) throw Error(path_ + ": cannot write");
        std::fprintf(out, "%s\nversion=1\nnRows=%zu\nnColumns=%zu\ninDegrees=%s\nendheader\ntime", title_.c_str(), count_, labels_.size() + 1,
                     inDegrees_ ? "yes" : "no");
        for (const auto& l : labels_) std::fprintf(out, "\t%s", l.c_str());
        std::fprintf(out, "\n");
        std::FILE* in = std::fopen((path_ + ".partial").c_str(), "r");
        char buf[65536];
        std::size_t n;
        while (in && (n = std::fread(buf, 1, sizeof buf, in)) > 0) std::fwrite(buf, 1, n, out);
        if (in) std::fclose(in);
        std::fclose(out);
        std::remove((path_ + ".partial").c_str());
    }

private:
    std::string path_, title_;
    std::vector<std::string> labels_;
    bool inDegrees_;
    std::FILE* rows_;
    std::size_t count_ = 0;
};

int recorder(const PipelineConfig& c) {
    const Model model = loadModel(c);
    const int nq = model.getNumCoordinates();
    auto in = BroadcastRing<OutputFrame>::attachReader(c.instance, "output");
    Stats stats(c, "recorder", -1);
    stats.publish();  // ready: attached before any frame is produced
    std::filesystem::create_directories(c.outputDirectory);
    std::vector<std::string> names, idLabels;
    std::vector<double> toDegrees, unit(static_cast<std::size_t>(nq), 1.0);
    for (const auto& co : model.coordinates) {
        names.push_back(co.name);
        idLabels.push_back(co.name + (co.motionType == MotionType::Rotational ? "_moment" : "_force"));
        toDegrees.push_back(co.motionType == MotionType::Rotational ? 180.0 / M_PI : 1.0);
    }
    const std::string dir = c.outputDirectory + "/";
    StreamingTable ik(dir + "ik.mot", "Coordinates", names, true), q(dir + "q.mot", "Coordinates", names, true), qd(dir + "qdot.sto", "Speeds", names, true),
        qdd(dir + "qddot.sto", "Accelerations", names, true), tau(dir + "tau.sto", "Inverse Dynamics Generalized Forces", idLabels, false);
    std::vector<std::string> latencyLabels = {"acquired_to_ik_start_us", "ik_us", "ik_end_to_sequenced_us", "filter_us", "id_us", "end_to_end_us"};
    StreamingTable lat(dir + "latency.sto", "Stage latencies", latencyLabels, false);
    const std::vector<double> one(6, 1.0);
    LatencyHistogram h[6];
    OutputFrame f;
    std::uint64_t lastSeq = 0;
    bool first = true;
    for (;;) {
        if (!in.read(f, WaitStrategy::Blocking, soon())) continue;
        if (f.flags & kEndOfStream) break;
        if (!first && f.sequence <= lastSeq) ++stats.upd().lost;  // never expected: out of order
        first = false;
        lastSeq = f.sequence;
        ik.append(f.time, f.qIk, toDegrees);
        q.append(f.time, f.q, toDegrees);
        qd.append(f.time, f.qd, toDegrees);
        qdd.append(f.time, f.qdd, toDegrees);
        tau.append(f.time, f.tau, unit);
        const std::uint64_t spans[6] = {f.t.ikStart - f.t.acquired, f.t.ikEnd - f.t.ikStart, f.t.sequenced - f.t.ikEnd,
                                        f.t.filtered - f.t.sequenced, f.t.idDone - f.t.filtered, f.t.idDone - f.t.acquired};
        double us[6];
        for (int k = 0; k < 6; ++k) {
            h[k].record(spans[k]);
            us[k] = 1e-3 * static_cast<double>(spans[k]);
        }
        lat.append(f.time, us, one);
        if (!stats.upd().firstAcquiredNs) stats.upd().firstAcquiredNs = f.t.acquired;
        stats.upd().lastDoneNs = f.t.idDone;
        ++stats.upd().framesIn;
        if ((stats.upd().framesIn & 63) == 0) {  // live percentiles for rtmsk top
            for (int k = 0; k < 6; ++k) {
                stats.upd().p50[k] = h[k].getPercentile(0.5);
                stats.upd().p99[k] = h[k].getPercentile(0.99);
                stats.upd().p999[k] = h[k].getPercentile(0.999);
                stats.upd().max[k] = h[k].getMax();
            }
            stats.publish();
        }
    }
    for (StreamingTable* t : {&ik, &q, &qd, &qdd, &tau, &lat}) t->finish();
    stats.upd().dropped = in.getLost();  // frames this reader was lapped on
    for (int k = 0; k < 6; ++k) {
        stats.upd().p50[k] = h[k].getPercentile(0.5);
        stats.upd().p99[k] = h[k].getPercentile(0.99);
        stats.upd().p999[k] = h[k].getPercentile(0.999);
        stats.upd().max[k] = h[k].getMax();
    }
    stats.upd().framesOut = stats.upd().framesIn;
    stats.upd().done = 1;
    stats.publish();
    return 0;
}

}  // namespace

int runStage(const std::string& role, const PipelineConfig& c, int index) {
    signal(SIGTERM, onTerm);
    signal(SIGINT, SIG_IGN);  // the supervisor decides when to stop
    if (c.lockMemory && mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
        std::fprintf(stderr, "rtmsk %s: warning: mlockall failed (%s); memory may page\n", role.c_str(), std::strerror(errno));
    if (role == "acquisition") return acquisition(c);
    if (role == "ik") return ikWorker(c, index);
    if (role == "sequencer") return sequencer(c);
    if (role == "filter") return filterStage(c);
    if (role == "dynamics") return dynamicsStage(c);
    if (role == "recorder") return recorder(c);
    throw Error("unknown pipeline stage '" + role + "'");
}

}  // namespace rtmsk::pipeline
