// dynamics: inverse dynamics on the filtered motion and plate loads, joint
// loads on the way, into the output ring that the recorder and every
// feedback reader share (the broadcast writer never waits for its readers),
// or, with [muscles] enabled, to the muscles stage (muscles.cpp), which
// writes the output ring.
// Stateless across frames but for the gait events ([gait]): the supervisor
// restarts it after a crash, and the replacement continues after the last
// frame in the output. (With
// loads.bodies = "auto" each plate's foot is held through a contact; a
// restart picks it again from the kinematics at the next frame.)
//
// loads.bodies = "auto": a plate pushing up by more than kContactN has its
// load applied to the foot (trial/lab_trial.hpp findFeet: a calcn* body and
// the toes it carries) whose body origins lie nearest the load's line of
// action, chosen when the contact starts and kept until the load falls
// below kReleaseN; between contacts the nearest foot each frame.
#include <algorithm>
#include <cstring>
#include <limits>
#include <optional>

#include "algorithm/inverse_dynamics.hpp"
#include "common/error.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "pipeline/registry.hpp"
#include "shm/broadcast_ring.hpp"
#include "shm/spsc_ring.hpp"
#include "trial/joint_loads.hpp"
#include "trial/gait_events.hpp"
#include "trial/ground_reaction_prediction.hpp"
#include "trial/lab_trial.hpp"

namespace rtmsk::pipeline {

using namespace rtmsk::shm;

namespace {

constexpr double kContactN = 50, kReleaseN = 20;

class Dynamics final : public Stage {
public:
    explicit Dynamics(const StageContext& ctx)
        : c_(ctx.config),
          fedInProcess_(ctx.fedInProcess),
          stop_(ctx.stopRequested),
          model_(loadOsimModel(ctx.plan.getModelFile())),
          nq_(model_.getNumCoordinates()),
          id_(model_),
          layout_(makeChannelLayout(channel::kFiltered, ctx.plan.counts)),
          stats_(c_, "dynamics", -1, !ctx.handedOver),
          q_(nq_),
          qd_(nq_),
          qdd_(nq_) {
        for (const auto& b : ctx.plan.labels.plateBodies) {
            if (b == kAutoPlateBody) {
                plateBody_.push_back(-1);
                continue;
            }
            const int idx = model_.findBody(b);
            if (idx < 0) throw Error(c_.file + ": 'loads.bodies': the model has no body '" + b + "'");
            plateBody_.push_back(idx);
        }
        if (c_.loads.autoBodies) {
            feet_ = findFeet(model_);
            if (feet_.size() < 2)
                throw Error(c_.file + ": 'loads.bodies' = \"auto\" needs a model with two feet (bodies named calcn*); " + c_.model.file +
                            " has " + std::to_string(feet_.size()) + ": name the bodies instead");
            for (int& b : plateBody_) b = feet_[0].body;
            latched_.assign(plateBody_.size(), false);
        }
        up_ = -model_.gravity.normalized();
        loads_.resize(plateBody_.size());
        if (c_.gait.events) {
            gait_.emplace(model_, c_.loads.predictsAny());
            footLoads_.reserve(plateBody_.size() + 2);
        }
        in_.emplace(SpscRing<FrameHeader>::attach(c_.instance, channel::kFiltered, layout_.frameBytes));
        const FrameHeader* last = nullptr;
        if (c_.muscles.enabled) {
            toMuscles_.emplace(SpscRing<FrameHeader>::attach(c_.instance, channel::kDynamics, layout_.frameBytes));
            last = toMuscles_->getLastPublished();
        } else {
            out_.emplace(BroadcastRing<FrameHeader>::attachWriter(c_.instance, channel::kOutput, layout_.frameBytes));
            last = out_->getLastPublished();
        }
        // Restarted after a crash: a frame it published but had not released yet comes again; skip it.
        if (last && !ctx.handedOver) published_ = last->sequence + 1;
    }

    // Handed over: with loads.bodies = "auto", each plate's foot and whether
    // a contact holds it (named bodies never change).
    // With [gait], the events' tracker and the split's state after them.
    std::size_t getHandoverBytes() const override { return getPlateBytes() + (gait_ ? kGaitStateBytes : 0); }
    void takeOver(const std::byte* state, bool) override {
        stats_.takeOver();
        if (out_) out_->continueAfterOtherWriter();
        const FrameHeader* last = toMuscles_ ? toMuscles_->getLastPublished() : out_->getLastPublished();
        published_ = last ? last->sequence + 1 : 0;
        for (std::size_t p = 0; p < plateBody_.size() && !feet_.empty(); ++p) {
            std::int32_t foot[2] = {feet_[0].body, 0};  // afresh: as the constructor chose
            if (state) std::memcpy(foot, state + sizeof foot * p, sizeof foot);
            plateBody_[p] = foot[0];
            latched_[p] = foot[1] != 0;
        }
        if (gait_) gait_->restoreState(state ? state + getPlateBytes() : nullptr);  // none: afresh, as after a restart
    }
    void handOver(std::byte* state) override {
        for (std::size_t p = 0; p < plateBody_.size() && !feet_.empty(); ++p) {
            const std::int32_t foot[2] = {plateBody_[p], latched_[p] ? 1 : 0};
            std::memcpy(state + sizeof foot * p, foot, sizeof foot);
        }
        if (gait_) gait_->saveState(state + getPlateBytes());
        stats_.publish();
    }

    Step step() override {
        const InputFrame input = peekInput(*in_, getHotWait(c_), fedInProcess_, stats_, published_);
        if (!input.frame) return input.step;
        const FrameHeader* f = input.frame;
        FrameHeader* claimed = toMuscles_ ? claimUnlessStopping(*toMuscles_, getHotWait(c_), stop_) : &out_->claim();
        if (!claimed) {  // stopping, and the muscles stage reads no more
            in_->release();
            return Step::Progress;
        }
        FrameHeader& o = *claimed;
        std::memcpy(static_cast<void*>(&o), f, layout_.frameBytes);  // the output carries the filtered frame, then adds to it
        const bool end = f->flags & kEndOfStream;
        if (!end && (f->flags & kInvalidPose)) {
            for (Field field : {Field::Tau, Field::JointMoment, Field::JointCenter, Field::JointLoads, Field::Activation, Field::ActuatorForce,
                                Field::PlateBody, Field::Reactions, Field::Contacts, Field::Gait, Field::FootLoads}) {
                double* v = layout_.upd(o, field);
                std::fill(v, v + layout_.getLength(field), std::numeric_limits<double>::quiet_NaN());
            }
            stampDone(o);
        } else if (!end) {
            const double *q = layout_.get(*f, Field::Q), *qd = layout_.get(*f, Field::Qd), *qdd = layout_.get(*f, Field::Qdd);
            for (int i = 0; i < nq_; ++i) q_[i] = q[i], qd_[i] = qd[i], qdd_[i] = qdd[i];
            const double* plates = layout_.get(*f, Field::PlateLoads);
            if (!feet_.empty()) calcPositionKinematics(model_, kin_, q_, false);
            for (std::size_t p = 0; p < plateBody_.size(); ++p) {
                const Eigen::Vector3d force(plates + 6 * p), moment(plates + 6 * p + 3);
                if (!feet_.empty()) plateBody_[p] = chooseFoot(p, force, moment, force.dot(up_));
                loads_[p] = makeAppliedPlateLoad(c_, plateBody_[p], plates + 6 * p, up_);
                // Which body, for what follows (joint reactions) and readers; none when the loads are predicted instead.
                layout_.upd(o, Field::PlateBody)[p] = c_.loads.predicted ? -1 : plateBody_[p];
            }
            // Predicted loads need ID without loads first (the total); events alone read the poses of ID with the plates.
            if (gait_ && c_.loads.predictsAny()) trackGait(f->time, o);
            const Eigen::VectorXd& tau = calcInverseDynamics(model_, id_, q_, qd_, qdd_, c_.loads.predictsAny() ? footLoads_ : loads_);
            if (gait_ && !c_.loads.predictsAny()) trackGait(f->time, o);
            std::copy(tau.data(), tau.data() + nq_, layout_.upd(o, Field::Tau));
            double *moment = layout_.upd(o, Field::JointMoment), *center = layout_.upd(o, Field::JointCenter);
            const std::vector<JointLoad>& joints = id_.getJointLoads();
            for (std::size_t j = 0; j < joints.size(); ++j)
                for (int a = 0; a < 3; ++a) {
                    moment[3 * j + static_cast<std::size_t>(a)] = joints[j].momentInChild[a];
                    center[3 * j + static_cast<std::size_t>(a)] = joints[j].centerInGround[a];
                }
            packJointLoads(joints, layout_.upd(o, Field::JointLoads));
            stampDone(o);
        }
        if (toMuscles_) toMuscles_->publish();
        else out_->publish();
        in_->release();
        return stats_.countPassedOn(end) ? Step::Ended : Step::Progress;
    }

    void finishWithoutEndFrame() override { stats_.finish(); }

private:
    static constexpr std::size_t kGaitStateBytes = LiveGroundReactions::kStateBytes;
    std::size_t getPlateBytes() const { return feet_.empty() ? 0 : 2 * sizeof(std::int32_t) * plateBody_.size(); }

    // [rt] The gait events of this pose (into Field::Gait) and, with
    // loads.source = "predicted" or "auto", the feet's loads from the
    // kinematics (into Field::FootLoads and footLoads_, what ID then
    // applies: with "auto", the plates' loads and the predicted feet's).
    // Predicting, it runs ID without loads itself (the total); else id_
    // holds this pose's ID.
    void trackGait(double time, FrameHeader& o) {
        if (c_.loads.predictsAny()) {
            const std::vector<AppliedLoad> none;
            calcInverseDynamics(model_, id_, q_, qd_, qdd_, none);
        }
        gait_->update(time, id_, qd_);
        bool predicted[2] = {c_.loads.predicted, c_.loads.predicted};
        if (c_.loads.predictedBesidePlates) {
            // The feet a loaded plate carries this frame, and the plates' wrench about the ground origin.
            bool onPlate[2] = {false, false};
            GroundWrench plates;
            for (const AppliedLoad& l : loads_) {
                if (l.body < 0) continue;
                plates.force += l.force;
                plates.moment += l.point.cross(l.force) + l.torque;
                for (int s = 0; s < 2; ++s) onPlate[s] = onPlate[s] || (l.body == gait_->getFeet().feet[s].calcn && l.force.dot(up_) > kContactN);
            }
            gait_->calcLoadsBesidePlates(onPlate, plates, predicted);
        }
        const GaitPhaseTracker& tracker = gait_->getTracker();
        double* g = layout_.upd(o, Field::Gait);
        for (int s = 0; s < 2; ++s) {
            const double last = tracker.getLastConfirmed(s);
            g[3 * s] = tracker.getStance(s);  // -1 before its first event
            g[3 * s + 1] = std::isnan(last) ? -1 : time - last;
            g[3 * s + 2] = predicted[s] ? 1 : 0;
        }
        double* out = layout_.upd(o, Field::FootLoads);
        std::fill(out, out + layout_.getLength(Field::FootLoads), std::numeric_limits<double>::quiet_NaN());
        if (!c_.loads.predictsAny()) return;
        const FootGroundReaction* feet = gait_->getLoads();
        for (int s = 0; s < 2; ++s)
            if (predicted[s])
                for (int a = 0; a < 3; ++a)
                    out[9 * s + a] = feet[s].force[a], out[9 * s + 3 + a] = feet[s].point[a], out[9 * s + 6 + a] = feet[s].torque[a];
        footLoads_.clear();
        if (c_.loads.predictedBesidePlates)
            for (const AppliedLoad& l : loads_)
                if (l.body >= 0) footLoads_.push_back(l);
        appendPredictedFootLoads(layout_, o, gait_->getFeet(), footLoads_);
    }

    // Without a muscles stage (and so without joint reactions), their stamps are this one's: zero spans.
    void stampDone(FrameHeader& o) const {
        o.stamp(Stamp::IdDone) = monotonicNanos();
        if (!toMuscles_) o.stamp(Stamp::MusclesDone) = o.stamp(Stamp::ReactionsDone) = o.getStamp(Stamp::IdDone);
    }

    // [rt] The foot plate p's load acts on this frame; moment is about the ground origin.
    int chooseFoot(std::size_t p, const Eigen::Vector3d& force, const Eigen::Vector3d& moment, double pushUp) {
        if (latched_[p] && pushUp > kReleaseN) return plateBody_[p];
        latched_[p] = pushUp > kContactN;
        const double f2 = force.squaredNorm();
        if (f2 < 1e-12) return plateBody_[p];
        // The line of action: through force x moment / |force|^2, along the force.
        const Eigen::Vector3d onLine = force.cross(moment) / f2, along = force / std::sqrt(f2);
        double nearest = std::numeric_limits<double>::infinity();
        int chosen = plateBody_[p];
        for (const Foot& foot : feet_)
            for (int b : foot.bodies) {
                const double d = (kin_.X_GB[static_cast<std::size_t>(b)].p - onLine).cross(along).norm();
                if (d < nearest) nearest = d, chosen = foot.body;
            }
        return chosen;
    }

    const PipelineConfig& c_;
    const bool fedInProcess_;
    const std::atomic<bool>& stop_;
    const Model model_;
    const int nq_;
    InverseDynamicsData id_;
    const FrameLayout layout_;
    Stats stats_;
    std::vector<int> plateBody_;
    std::vector<Foot> feet_;     // loads.bodies = "auto" only
    std::vector<bool> latched_;  // per plate: in a contact, its foot held
    KinematicsData kin_{model_};
    Eigen::Vector3d up_;
    std::vector<AppliedLoad> loads_;
    // [gait] and loads.source = "predicted" (doc/kinetics.md). Its state goes
    // with a hand-over; a replacement after a crash starts afresh (unknown
    // stance until each foot's next event; meanwhile the lower foot carries the load).
    std::optional<LiveGroundReactions> gait_;
    std::vector<AppliedLoad> footLoads_;
    Eigen::VectorXd q_, qd_, qdd_;
    std::optional<SpscRing<FrameHeader>> in_;
    std::optional<SpscRing<FrameHeader>> toMuscles_;  // [muscles] enabled
    std::optional<BroadcastRing<FrameHeader>> out_;   // otherwise
    std::uint64_t published_ = 0;  // frames below this sequence are already in the output
};

}  // namespace

std::unique_ptr<Stage> makeDynamics(const StageContext& ctx) { return std::make_unique<Dynamics>(ctx); }

}  // namespace rtmsk::pipeline
