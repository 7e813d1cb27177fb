// joint_reactions ([joint_reactions] joints or knee_contact given): OpenSim's
// JointReaction on each frame after the muscles stage, at the filtered pose
// and speeds, with the muscles' forces and the reserves' (the frame's
// actuator forces), the plates as the dynamics stage applied them, and the
// accelerations of forward dynamics (algorithm/joint_reaction.hpp); then
// each knee's contact force split medial and lateral
// (trial/joint_reactions.hpp). Into the output ring the recorder and every
// feedback reader share. A frame without a pose, or whose static
// optimisation failed, carries NaN reactions (flagged as its muscles are).
// Stateless across frames: restarted after a crash, the replacement
// continues after the last frame in the output.
#include <algorithm>
#include <cstring>
#include <limits>
#include <optional>

#include "algorithm/joint_reaction.hpp"
#include "common/error.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "pipeline/registry.hpp"
#include "shm/broadcast_ring.hpp"
#include "shm/spsc_ring.hpp"

namespace rtmsk::pipeline {

using namespace rtmsk::shm;

namespace {

class JointReactions final : public Stage {
public:
    explicit JointReactions(const StageContext& ctx)
        : c_(ctx.config), fedInProcess_(ctx.fedInProcess), model_(loadOsimModel(ctx.plan.getModelFile())),
          problem_(makeJointReactionProblem(ctx.plan, model_)), knees_(makeKneeContacts(ctx.plan, model_)), data_(problem_),
          nq_(model_.getNumCoordinates()), nm_(static_cast<int>(model_.muscles.size())), layout_(makeChannelLayout(channel::kOutput, ctx.plan.counts)),
          stats_(c_, "joint_reactions", -1), q_(nq_), qd_(nq_), muscleForces_(nm_),
          actuatorForces_(static_cast<Eigen::Index>(problem_.getActuators().size())), up_(-model_.gravity.normalized()) {
        if (problem_.getReactions().size() != ctx.plan.counts.reactions || 2 * knees_.size() != ctx.plan.counts.contacts)
            throw Error("the joint reactions stage finds " + std::to_string(problem_.getReactions().size()) + " reactions and " +
                        std::to_string(knees_.size()) + " knees but the pipeline's frames carry " + std::to_string(ctx.plan.counts.reactions) +
                        " and " + std::to_string(ctx.plan.counts.contacts / 2));
        if (static_cast<std::uint32_t>(nm_ + problem_.getActuators().size()) != ctx.plan.counts.actuators)
            throw Error("the joint reactions stage applies " + std::to_string(nm_ + problem_.getActuators().size()) +
                        " actuators but the muscles stage solves for " + std::to_string(ctx.plan.counts.actuators));
        if (c_.loads.predictsAny()) gait_ = findGaitFeet(model_);
        plateLoads_.reserve(static_cast<std::size_t>(plateCount_) + 2);
        in_.emplace(SpscRing<FrameHeader>::attach(c_.instance, channel::kMuscles, layout_.frameBytes));
        out_.emplace(BroadcastRing<FrameHeader>::attachWriter(c_.instance, channel::kOutput, layout_.frameBytes));
        // Restarted after a crash: a frame it published but had not released yet comes again; skip it.
        if (const FrameHeader* last = out_->getLastPublished()) published_ = last->sequence + 1;
    }

    Step step() override {
        const InputFrame input = peekInput(*in_, getHotWait(c_), fedInProcess_, stats_, published_);
        if (!input.frame) return input.step;
        const FrameHeader* f = input.frame;
        FrameHeader& o = out_->claim();
        std::memcpy(static_cast<void*>(&o), f, layout_.frameBytes);
        const bool end = f->flags & kEndOfStream;
        if (!end && (f->flags & (kInvalidPose | kStaticOptimizationFailed))) {
            for (Field field : {Field::Reactions, Field::Contacts}) {
                double* v = layout_.upd(o, field);
                std::fill(v, v + layout_.getLength(field), std::numeric_limits<double>::quiet_NaN());
            }
            o.stamp(Stamp::ReactionsDone) = monotonicNanos();
        } else if (!end) {
            solve(o);
            o.stamp(Stamp::ReactionsDone) = monotonicNanos();
        }
        out_->publish();
        in_->release();
        return stats_.countPassedOn(end) ? Step::Ended : Step::Progress;
    }

    void finishWithoutEndFrame() override { stats_.finish(); }

private:
    // [rt] The frame's reactions and knee contacts.
    void solve(FrameHeader& o) {
        const double *q = layout_.get(o, Field::Q), *qd = layout_.get(o, Field::Qd), *force = layout_.get(o, Field::ActuatorForce);
        for (int i = 0; i < nq_; ++i) q_[i] = q[i], qd_[i] = qd[i];
        for (int m = 0; m < nm_; ++m) muscleForces_[m] = force[m];
        for (Eigen::Index a = 0; a < actuatorForces_.size(); ++a) actuatorForces_[a] = force[nm_ + a];
        const double *plates = layout_.get(o, Field::PlateLoads), *bodies = layout_.get(o, Field::PlateBody);
        plateLoads_.clear();
        for (int p = 0; p < plateCount_; ++p)
            if (const int body = static_cast<int>(bodies[p]); body > 0) plateLoads_.push_back(makeAppliedPlateLoad(c_, body, plates + 6 * p, up_));
        if (gait_) appendPredictedFootLoads(layout_, o, *gait_, plateLoads_);
        const std::vector<ReactionLoad>& reactions = calcJointReactions(problem_, data_, q_, qd_, muscleForces_, actuatorForces_, plateLoads_);
        double* out = layout_.upd(o, Field::Reactions);
        for (std::size_t k = 0; k < reactions.size(); ++k)
            for (int a = 0; a < 3; ++a) {
                out[9 * k + static_cast<std::size_t>(a)] = reactions[k].force[a];
                out[9 * k + 3 + static_cast<std::size_t>(a)] = reactions[k].moment[a];
                out[9 * k + 6 + static_cast<std::size_t>(a)] = reactions[k].point[a];
            }
        double* contact = layout_.upd(o, Field::Contacts);
        const auto& poses = data_.getPoses();
        for (std::size_t k = 0; k < knees_.size(); ++k) {
            const KneeContactSpec& knee = knees_[k];
            const KneeContact split = calcKneeContact(knee, data_.getJointLoads()[static_cast<std::size_t>(knee.joint)], poses[static_cast<std::size_t>(knee.tibia)]);
            contact[2 * k] = split.medial;
            contact[2 * k + 1] = split.lateral;
        }
    }

    const PipelineConfig& c_;
    const bool fedInProcess_;
    const Model model_;
    const JointReactionProblem problem_;
    const std::vector<KneeContactSpec> knees_;
    JointReactionData data_;
    const int nq_, nm_;
    const FrameLayout layout_;
    Stats stats_;
    Eigen::VectorXd q_, qd_, muscleForces_, actuatorForces_;
    const Eigen::Vector3d up_;
    const int plateCount_ = static_cast<int>(layout_.getLength(Field::PlateBody));
    std::vector<AppliedLoad> plateLoads_;
    std::optional<GaitFeet> gait_;  // loads.source = "predicted" or "auto": the feet the frames' FootLoads act on
    std::optional<SpscRing<FrameHeader>> in_;
    std::optional<BroadcastRing<FrameHeader>> out_;
    std::uint64_t published_ = 0;  // frames below this sequence are already in the output
};

}  // namespace

std::unique_ptr<Stage> makeJointReactions(const StageContext& ctx) { return std::make_unique<JointReactions>(ctx); }

}  // namespace rtmsk::pipeline
