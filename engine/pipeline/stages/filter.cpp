// filter: the real-time low-pass on the IK poses, giving q, q' and q'', and on
// the plate loads, at one cut-off (mismatched cut-offs make moment artefacts).
#include <optional>

#include "parsers/osim/osim_loader.hpp"
#include "pipeline/registry.hpp"
#include "shm/spsc_ring.hpp"
#include "signal/filters.hpp"

namespace rtmsk::pipeline {

using namespace rtmsk::shm;

namespace {

class Filter final : public Stage {
public:
    explicit Filter(const StageContext& ctx)
        : c_(ctx.config), nq_(static_cast<int>(ctx.startup.counts.coordinates)), np_(static_cast<int>(ctx.startup.counts.plates)),
          inLayout_(makeChannelLayout(channel::kSequenced, ctx.startup.counts)),
          outLayout_(makeChannelLayout(channel::kFiltered, ctx.startup.counts)), stats_(c_, "filter", -1), qFilter_(nq_, c_.cutoffHz),
          loadFilter_(6 * np_, c_.cutoffHz), q_(nq_), loads_(6 * np_) {
        in_.emplace(SpscRing<FrameHeader>::attach(c_.instance, channel::kSequenced, inLayout_.frameBytes));
        out_.emplace(SpscRing<FrameHeader>::attach(c_.instance, channel::kFiltered, outLayout_.frameBytes));
    }

    Step step() override {
        const FrameHeader* f = in_->peek(getHotWait(c_), soon());
        if (!f) return Step::Idle;
        FrameHeader* o = nullptr;
        while (!(o = out_->claim(getHotWait(c_), soon()))) {
        }
        *o = *f;
        const bool end = f->flags & kEndOfStream;
        if (!end) {
            const double* qIk = inLayout_.get(*f, Field::QIk);
            const double* plates = inLayout_.get(*f, Field::Plates);
            std::copy(qIk, qIk + nq_, outLayout_.upd(*o, Field::QIk));
            for (int i = 0; i < nq_; ++i) q_[i] = qIk[i];
            // Plates filtered as force and moment about the ground origin: smooth
            // even when the centre of pressure is undefined (foot off the plate).
            for (int p = 0; p < np_; ++p) {
                const Eigen::Vector3d F(plates + 9 * p), P(plates + 9 * p + 3), T(plates + 9 * p + 6);
                loads_.segment<3>(6 * p) = F;
                loads_.segment<3>(6 * p + 3) = P.cross(F) + T;
            }
            if (!qFilter_.isStarted()) {
                qFilter_.reset(q_);
                loadFilter_.reset(loads_);
            } else {
                qFilter_.update(f->time - lastTime_, q_);
                loadFilter_.update(f->time - lastTime_, loads_);
            }
            lastTime_ = f->time;
            double *q = outLayout_.upd(*o, Field::Q), *qd = outLayout_.upd(*o, Field::Qd), *qdd = outLayout_.upd(*o, Field::Qdd);
            for (int i = 0; i < nq_; ++i) {
                q[i] = qFilter_.getValue()[i];
                qd[i] = qFilter_.getRate()[i];
                qdd[i] = qFilter_.getAcceleration()[i];
            }
            double* filteredLoads = outLayout_.upd(*o, Field::PlateLoads);
            for (int k = 0; k < 6 * np_; ++k) filteredLoads[k] = loadFilter_.getValue()[k];
            o->stamp(Stamp::Filtered) = monotonicNanos();
        }
        in_->release();
        out_->publish();
        return stats_.countPassedOn(end) ? Step::Ended : Step::Progress;
    }

private:
    const PipelineConfig& c_;
    const int nq_, np_;
    const FrameLayout inLayout_, outLayout_;
    Stats stats_;
    RealtimeLowpass qFilter_, loadFilter_;
    Eigen::VectorXd q_, loads_;
    double lastTime_ = 0;
    std::optional<SpscRing<FrameHeader>> in_, out_;
};

}  // namespace

std::unique_ptr<Stage> makeFilter(const StageContext& ctx) { return std::make_unique<Filter>(ctx); }

}  // namespace rtmsk::pipeline
