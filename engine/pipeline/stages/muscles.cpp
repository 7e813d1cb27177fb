// muscles ([muscles] enabled): static optimisation of the model's muscles
// and the reserves against each frame's generalized forces from the dynamics
// stage, at its filtered pose and speeds, into the output ring the recorder
// and every feedback reader share. Its activations and forces go in the
// frame; a frame that does not converge is flagged kStaticOptimizationFailed
// and counted, its last iterate kept. The solver warm-starts from the frame
// before (algorithm/static_optimization.hpp); after a frame without a pose it
// starts cold, as the filter starts afresh.
// Restarted after a crash: the replacement starts cold and continues after
// the last frame in the output.
#include <algorithm>
#include <cstring>
#include <limits>
#include <optional>

#include "algorithm/static_optimization.hpp"
#include "common/error.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "pipeline/registry.hpp"
#include "shm/broadcast_ring.hpp"
#include "shm/spsc_ring.hpp"

namespace rtmsk::pipeline {

using namespace rtmsk::shm;

namespace {

class Muscles final : public Stage {
public:
    explicit Muscles(const StageContext& ctx)
        : c_(ctx.config), fedInProcess_(ctx.fedInProcess), stop_(ctx.stopRequested), model_(loadOsimModel(ctx.plan.getModelFile())),
          problem_(makeMuscleProblem(ctx.plan, model_)), workspace_(problem_), nq_(model_.getNumCoordinates()),
          layout_(makeChannelLayout(channel::kOutput, ctx.plan.counts)), stats_(c_, "muscles", -1), q_(nq_), qd_(nq_), tau_(nq_),
          activation_(Eigen::VectorXd::Zero(problem_.getNumActuators())), actuatorForce_(Eigen::VectorXd::Zero(problem_.getNumActuators())) {
        if (static_cast<std::uint32_t>(problem_.getNumActuators()) != ctx.plan.counts.actuators)
            throw Error("the muscles stage finds " + std::to_string(problem_.getNumActuators()) + " actuators but the pipeline's frames carry " +
                        std::to_string(ctx.plan.counts.actuators));
        in_.emplace(SpscRing<FrameHeader>::attach(c_.instance, channel::kDynamics, makeChannelLayout(channel::kDynamics, ctx.plan.counts).frameBytes));
        const FrameHeader* last = nullptr;
        if (c_.jointReactions.enabled) {
            toReactions_.emplace(SpscRing<FrameHeader>::attach(c_.instance, channel::kMuscles, layout_.frameBytes));
            last = toReactions_->getLastPublished();
        } else {
            out_.emplace(BroadcastRing<FrameHeader>::attachWriter(c_.instance, channel::kOutput, layout_.frameBytes));
            last = out_->getLastPublished();
        }
        // Restarted after a crash: a frame it published but had not released yet comes again; skip it.
        if (last) published_ = last->sequence + 1;
    }

    Step step() override {
        const InputFrame input = peekInput(*in_, getHotWait(c_), fedInProcess_, stats_, published_);
        if (!input.frame) return input.step;
        const FrameHeader* f = input.frame;
        FrameHeader* claimed = toReactions_ ? claimUnlessStopping(*toReactions_, getHotWait(c_), stop_) : &out_->claim();
        if (!claimed) {  // stopping, and the joint reactions stage reads no more
            in_->release();
            return Step::Progress;
        }
        FrameHeader& o = *claimed;
        std::memcpy(static_cast<void*>(&o), f, layout_.frameBytes);
        const bool end = f->flags & kEndOfStream;
        if (!end && (f->flags & kInvalidPose)) {
            for (Field field : {Field::Activation, Field::ActuatorForce}) {
                double* v = layout_.upd(o, field);
                std::fill(v, v + layout_.getLength(field), std::numeric_limits<double>::quiet_NaN());
            }
            workspace_.warm = false;  // the motion after the gap is not continuous with the one before
            stampDone(o);
        } else if (!end) {
            solve(o);
            stampDone(o);
        }
        if (toReactions_) toReactions_->publish();
        else out_->publish();
        in_->release();
        return stats_.countPassedOn(end) ? Step::Ended : Step::Progress;
    }

    void finishWithoutEndFrame() override { stats_.finish(); }

private:
    // Without a joint reactions stage, its stamp is this one's: a zero span.
    void stampDone(FrameHeader& o) const {
        o.stamp(Stamp::MusclesDone) = monotonicNanos();
        if (!toReactions_) o.stamp(Stamp::ReactionsDone) = o.getStamp(Stamp::MusclesDone);
    }

    // [rt] Static optimisation against this frame's generalized forces.
    void solve(FrameHeader& o) {
        const double *q = layout_.get(o, Field::Q), *qd = layout_.get(o, Field::Qd), *tau = layout_.get(o, Field::Tau);
        for (int i = 0; i < nq_; ++i) q_[i] = q[i], qd_[i] = qd[i], tau_[i] = tau[i];
        const StaticOptimizationStatus s = solveStaticOptimization(problem_, workspace_, q_, qd_, tau_, activation_, actuatorForce_);
        std::copy(activation_.data(), activation_.data() + activation_.size(), layout_.upd(o, Field::Activation));
        std::copy(actuatorForce_.data(), actuatorForce_.data() + actuatorForce_.size(), layout_.upd(o, Field::ActuatorForce));
        if (!s.converged) {
            o.flags |= kStaticOptimizationFailed;
            ++stats_.upd().soFailures;
        }
    }

    const PipelineConfig& c_;
    const bool fedInProcess_;
    const std::atomic<bool>& stop_;
    const Model model_;
    const StaticOptimizationProblem problem_;
    StaticOptimizationWorkspace workspace_;
    const int nq_;
    const FrameLayout layout_;
    Stats stats_;
    Eigen::VectorXd q_, qd_, tau_, activation_, actuatorForce_;
    std::optional<SpscRing<FrameHeader>> in_;
    std::optional<SpscRing<FrameHeader>> toReactions_;  // [joint_reactions] given
    std::optional<BroadcastRing<FrameHeader>> out_;     // otherwise
    std::uint64_t published_ = 0;  // frames below this sequence are already in the output
};

}  // namespace

std::unique_ptr<Stage> makeMuscles(const StageContext& ctx) { return std::make_unique<Muscles>(ctx); }

}  // namespace rtmsk::pipeline
