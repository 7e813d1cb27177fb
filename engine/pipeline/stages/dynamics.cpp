// dynamics: inverse dynamics on the filtered motion and plate loads, joint
// loads on the way, into the output ring that the recorder and every
// feedback reader share. The broadcast writer never waits for its readers.
// Stateless across frames: the supervisor restarts it after a crash, and the
// replacement continues after the last frame in the output.
#include <cstring>
#include <optional>

#include "algorithm/inverse_dynamics.hpp"
#include "common/error.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "pipeline/registry.hpp"
#include "shm/broadcast_ring.hpp"
#include "shm/spsc_ring.hpp"

namespace rtmsk::pipeline {

using namespace rtmsk::shm;

namespace {

class Dynamics final : public Stage {
public:
    explicit Dynamics(const StageContext& ctx)
        : c_(ctx.config), model_(loadOsimModel(c_.modelFile)), nq_(model_.getNumCoordinates()), id_(model_),
          layout_(makeChannelLayout(channel::kFiltered, ctx.startup.counts)), stats_(c_, "dynamics", -1), q_(nq_), qd_(nq_), qdd_(nq_) {
        for (const auto& b : ctx.startup.labels.plateBodies) {
            const int idx = model_.findBody(b);
            if (idx < 0) throw Error(c_.file + ": 'loads.bodies': the model has no body '" + b + "'");
            plateBody_.push_back(idx);
        }
        loads_.resize(plateBody_.size());
        in_.emplace(SpscRing<FrameHeader>::attach(c_.instance, channel::kFiltered, layout_.frameBytes));
        out_.emplace(BroadcastRing<FrameHeader>::attachWriter(c_.instance, channel::kOutput, layout_.frameBytes));
        // Restarted after a crash: a frame it published but had not released yet comes again; skip it.
        if (const FrameHeader* last = out_->getLastPublished()) published_ = last->sequence + 1;
    }

    Step step() override {
        const FrameHeader* f = in_->peek(getHotWait(c_), soon());
        if (!f) {
            stats_.publish();
            return Step::Idle;
        }
        if (!(f->flags & kEndOfStream) && f->sequence < published_) {  // published by the stage this one replaced
            in_->release();
            return Step::Progress;
        }
        FrameHeader& o = out_->claim();
        std::memcpy(static_cast<void*>(&o), f, layout_.frameBytes);  // the output carries the filtered frame, then adds to it
        const bool end = f->flags & kEndOfStream;
        if (!end) {
            const double *q = layout_.get(*f, Field::Q), *qd = layout_.get(*f, Field::Qd), *qdd = layout_.get(*f, Field::Qdd);
            for (int i = 0; i < nq_; ++i) q_[i] = q[i], qd_[i] = qd[i], qdd_[i] = qdd[i];
            const double* plates = layout_.get(*f, Field::PlateLoads);
            for (std::size_t p = 0; p < plateBody_.size(); ++p)
                loads_[p] = makePlateLoad(plateBody_[p], Eigen::Vector3d::Zero(), Eigen::Vector3d(plates + 6 * p), Eigen::Vector3d(plates + 6 * p + 3));
            const Eigen::VectorXd& tau = calcInverseDynamics(model_, id_, q_, qd_, qdd_, loads_);
            std::copy(tau.data(), tau.data() + nq_, layout_.upd(o, Field::Tau));
            double *moment = layout_.upd(o, Field::JointMoment), *center = layout_.upd(o, Field::JointCenter);
            const std::vector<JointLoad>& joints = id_.getJointLoads();
            for (std::size_t j = 0; j < joints.size(); ++j)
                for (int a = 0; a < 3; ++a) {
                    moment[3 * j + static_cast<std::size_t>(a)] = joints[j].momentInChild[a];
                    center[3 * j + static_cast<std::size_t>(a)] = joints[j].centerInGround[a];
                }
            o.stamp(Stamp::IdDone) = monotonicNanos();
        }
        out_->publish();
        in_->release();
        return stats_.countPassedOn(end) ? Step::Ended : Step::Progress;
    }

    void finishWithoutEndFrame() override { stats_.finish(); }

private:
    const PipelineConfig& c_;
    const Model model_;
    const int nq_;
    InverseDynamicsData id_;
    const FrameLayout layout_;
    Stats stats_;
    std::vector<int> plateBody_;
    std::vector<AppliedLoad> loads_;
    Eigen::VectorXd q_, qd_, qdd_;
    std::optional<SpscRing<FrameHeader>> in_;
    std::optional<BroadcastRing<FrameHeader>> out_;
    std::uint64_t published_ = 0;  // frames below this sequence are already in the output
};

}  // namespace

std::unique_ptr<Stage> makeDynamics(const StageContext& ctx) { return std::make_unique<Dynamics>(ctx); }

}  // namespace rtmsk::pipeline
