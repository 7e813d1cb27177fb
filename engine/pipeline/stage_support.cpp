// What every stage shares: counters, the marker and sensor binding, the muscles problem.
#include <unistd.h>

#include <algorithm>
#include <memory>

#include "common/error.hpp"
#include "pipeline/registry.hpp"
#include "pipeline/stage.hpp"
#include "shm/clock.hpp"
#include "trial/so_problem.hpp"
#include "parsers/setup/ik_setup.hpp"

namespace rtmsk::pipeline {

using namespace rtmsk::shm;

const char* getSpanName(std::uint32_t span) {
    static const std::vector<std::string> names = [] {
        std::vector<std::string> n;
        for (std::uint32_t s = 0; s + 1 < kNumStamps; ++s) n.push_back(std::string(kStampNames[s]) + "_to_" + kStampNames[s + 1]);
        n.push_back("end_to_end");
        return n;
    }();
    return span < names.size() ? names[span].c_str() : "?";
}

std::uint64_t soon() { return monotonicNanos() + kPollNs; }

Stats::Stats(const PipelineConfig& c, const std::string& role, int index, bool announce)
    : slot_(LatestValue<StageStats>::attach(c.instance, getStatsChannelName(role, index), Access::ReadWrite)),
      pid_(static_cast<std::uint64_t>(getpid())),
      pidStartTime_(processStartTime(getpid())) {
    if (!announce) return;
    takeOver();       // a restarted worker continues its predecessor's counts
    slot_.write(s_);  // heartbeat unchanged: not ready yet
}
void Stats::takeOver() {
    slot_.read(s_);
    s_.pid = pid_;
    s_.pidStartTime = pidStartTime_;
}
void Stats::publish() {
    s_.heartbeatNs = monotonicNanos();
    slot_.write(s_);
}
void Stats::publishIfDue() {
    // A clock read (vDSO, no syscall) per frame; a write every kBeatNs, so
    // the heartbeat stays fresh however slow or fast frames come.
    if (monotonicNanos() - s_.heartbeatNs > kBeatNs) publish();
}
bool Stats::countPassedOn(bool end) {
    ++s_.framesIn;
    ++s_.framesOut;
    if (end) finish();
    else publishIfDue();
    return end;
}
void Stats::finish() {
    s_.done = 1;
    publish();
}

IkTaskBinding bindDriverMarkers(const RunPlan& plan, const Model& model, const std::vector<std::string>& driverMarkers) {
    const PipelineConfig& c = plan.config;
    if (driverMarkers.empty()) return {};  // an IMU-only driver: orientation tasks alone
    return bindIkTasks(model, driverMarkers, "driver " + c.driver.plugin, c.ik.tasksFile.empty() ? std::vector<IkTaskSpec>{} : readIkTaskSet(c.ik.tasksFile));
}

OrientationBinding bindDriverOrientations(const RunPlan& plan, const Model& model, const std::vector<std::string>& driverSensors) {
    const PipelineConfig& c = plan.config;
    OrientationBinding b;
    for (std::size_t s = 0; s < driverSensors.size(); ++s)
        for (std::size_t i = 0; i < model.imus.size(); ++i)
            if (model.imus[i].name == driverSensors[s]) {
                b.tasks.push_back({static_cast<int>(i), 1.0});
                b.driverSensor.push_back(static_cast<int>(s));
                b.names.push_back(driverSensors[s]);
            }
    if (!driverSensors.empty() && b.tasks.empty())
        throw Error("driver plugin " + c.driver.plugin + " delivers " + std::to_string(driverSensors.size()) + " orientations (" + driverSensors.front() +
                    ", ...) but " + plan.getModelFile() + (model.imus.empty() ? " has no IMUs: calibrate it first (rtmsk imu place)" : " has no IMU of those names"));
    return b;
}

StaticOptimizationProblem makeMuscleProblem(const RunPlan& plan, const Model& model) {
    const PipelineConfig& c = plan.config;
    try {
        return makeStaticOptimizationProblem(model, c.muscles.reservesFile.empty() ? std::vector<std::string>{} : std::vector<std::string>{c.muscles.reservesFile},
                                             c.muscles.solver);
    } catch (const Error& e) {
        throw Error(c.file + ": 'muscles.enabled': " + e.what());
    }
}

JointReactionProblem makeJointReactionProblem(const RunPlan& plan, const Model& model) {
    const JointReactionsSection& s = plan.config.jointReactions;
    const StaticOptimizationProblem muscles = makeMuscleProblem(plan, model);
    std::vector<JointReactionSpec> reactions;
    try {
        // Only knee contact asked for: no reactions reported (the contacts use every joint's load anyway).
        if (!s.joints.empty()) reactions = bindJointReactions(model, s.joints, s.onBodies, s.inFrames, nullptr);
    } catch (const Error& e) {
        throw Error(plan.config.file + ": [joint_reactions]: " + e.what());
    }
    return JointReactionProblem(model, muscles.getReserves(), std::move(reactions));
}

std::vector<KneeContactSpec> makeKneeContacts(const RunPlan& plan, const Model& model) {
    const JointReactionsSection& s = plan.config.jointReactions;
    try {
        return bindKneeContacts(model, s.kneeContact, s.intercondylarDistanceM);
    } catch (const Error& e) {
        throw Error(plan.config.file + ": 'joint_reactions.knee_contact': " + e.what());
    }
}

AppliedLoad makeAppliedPlateLoad(const PipelineConfig& c, int body, const double* plateLoad, const Eigen::Vector3d& up) {
    Eigen::Vector3d force(plateLoad), moment(plateLoad + 3);
    if (c.loads.minLoadN > 0 && force.dot(up) < c.loads.minLoadN) force.setZero(), moment.setZero();
    return makePlateLoad(body, Eigen::Vector3d::Zero(), force, moment);
}

void copyMeasuredFields(const FrameLayout& inLayout, const FrameHeader& in, const FrameLayout& outLayout, FrameHeader& out) {
    for (Field field : {Field::Markers, Field::Plates, Field::MarkerFill, Field::PlateEvents}) {
        const double* v = inLayout.get(in, field);
        std::copy(v, v + inLayout.getLength(field), outLayout.upd(out, field));
    }
}

void appendPredictedFootLoads(const FrameLayout& layout, const FrameHeader& frame, const GaitFeet& feet, std::vector<AppliedLoad>& loads) {
    const double* v = layout.get(frame, Field::FootLoads);
    for (std::uint32_t s = 0; s < 2 && v && layout.getLength(Field::FootLoads) >= 18; ++s) {
        AppliedLoad l;
        l.body = feet.feet[s].calcn;
        l.force = Eigen::Vector3d(v + 9 * s);
        l.hasPoint = true;
        l.point = Eigen::Vector3d(v + 9 * s + 3);
        l.torque = Eigen::Vector3d(v + 9 * s + 6);
        if (l.force.allFinite() && l.point.allFinite() && l.torque.allFinite() && (l.force.squaredNorm() > 0 || l.torque.squaredNorm() > 0))
            loads.push_back(l);
    }
}

bool isStageProcessAlive(const StageStats& s) {
    return s.pid > 0 && shm::isProcessAlive(static_cast<pid_t>(s.pid)) && shm::processStartTime(static_cast<pid_t>(s.pid)) == s.pidStartTime;
}

}  // namespace rtmsk::pipeline
