// ik: takes marker frames from the shared queue (each frame to exactly one
// worker), solves IK warm-started from its own previous frame, and hands the
// pose to the sequencer on its own ring. Stateless across crashes: the
// supervisor restarts a dead worker, and the frame it held is counted lost.
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>

#include "parsers/osim/osim_loader.hpp"
#include "trial/imu_placement.hpp"
#include "pipeline/registry.hpp"
#include "shm/latest_value.hpp"
#include "shm/spsc_ring.hpp"
#include "shm/work_queue.hpp"

namespace rtmsk::pipeline {

using namespace rtmsk::shm;

namespace {

class IkWorker final : public Stage {
public:
    explicit IkWorker(const StageContext& ctx)
        : c_(ctx.config), stop_(ctx.stopRequested), index_(ctx.index), model_(loadOsimModel(ctx.plan.getModelFile())),
          bind_(bindDriverMarkers(ctx.plan, model_, ctx.plan.labels.markers)), sensors_(bindDriverOrientations(ctx.plan, model_, ctx.plan.labels.orientations)),
          problem_(model_, bind_.markerTasks, bind_.coordinateTasks, c_.ik.solver, sensors_.tasks),
          ws_(problem_), inLayout_(makeChannelLayout(channel::kMarkers, ctx.plan.counts)),
          outLayout_(makeChannelLayout(channel::kIk, ctx.plan.counts)), stats_(c_, "ik", index_) {
        observed_.resize(3, static_cast<Eigen::Index>(bind_.markerTasks.size()));
        orientations_.resize(sensors_.tasks.size());
        sensorToGround_ = makeSensorToOpenSim({c_.imu.sensorToOpenSim[0], c_.imu.sensorToOpenSim[1], c_.imu.sensorToOpenSim[2]});
        targets_.resize(static_cast<Eigen::Index>(bind_.coordinateTasks.size()));
        for (std::size_t j = 0; j < bind_.coordinateTasks.size(); ++j)
            targets_[static_cast<Eigen::Index>(j)] = model_.coordinates[static_cast<std::size_t>(bind_.coordinateTasks[j].coordinate)].defaultValue;
        queue_.emplace(WorkQueue<FrameHeader>::attach(c_.instance, channel::kMarkers, inLayout_.frameBytes));
        out_.emplace(SpscRing<FrameHeader>::attach(c_.instance, getChannelName(channel::kIk, index_), outLayout_.frameBytes));
        doorbell_.emplace(LatestValue<std::uint64_t>::attach(c_.instance, channel::kIkDoorbell, Access::ReadWrite));
        for (int w = 0; w < c_.ik.workers && c_.ik.workers > 1; ++w)
            poses_.push_back(LatestValue<IkPose>::attach(c_.instance, channel::kIkPose + std::to_string(w), w == index_ ? Access::ReadWrite : Access::ReadOnly,
                                                         IkPose::getBytes(ctx.plan.counts.coordinates)));
    }

    Step step() override {
        const auto taken = queue_->take(getHotWait(c_), soon());
        if (!taken.frame) {
            stats_.publish();
            return Step::Idle;
        }
        const FrameHeader& in = *taken.frame;
        FrameHeader* f = claimUnlessStopping(*out_, getHotWait(c_), stop_);
        if (!f) {  // stopping, and the sequencer reads no more
            queue_->finish(taken);
            return Step::Progress;
        }
        *f = in;
        f->worker = index_;
        const bool end = in.flags & kEndOfStream;
        if (!end) {
            f->stamp(Stamp::IkStart) = monotonicNanos();
            const double* markers = inLayout_.get(in, Field::Markers);
            for (Eigen::Index i = 0; i < observed_.cols(); ++i) observed_.col(i) = Eigen::Map<const Eigen::Vector3d>(markers + 3 * i);
            const double* sensors = inLayout_.get(in, Field::Orientations);
            for (std::size_t i = 0; i < orientations_.size(); ++i) {
                const double* w = sensors + 4 * i;  // w, x, y, z: R_WS; NaN (missing) stays NaN
                orientations_[i] = sensorToGround_ * Eigen::Quaterniond(w[0], w[1], w[2], w[3]).toRotationMatrix();
            }
            copyMeasuredFields(inLayout_, in, outLayout_, *f);
            // A marker gap filling placed counts for gaps.filled_weight of its task's weight.
            const double* fill = inLayout_.get(in, Field::MarkerFill);
            if (c_.gaps.enabled)
                for (std::size_t i = 0; i < static_cast<std::size_t>(inLayout_.getLength(Field::MarkerFill)); ++i)
                    ws_.setMarkerWeightFactor(i, fill[i] == 1.0 ? c_.gaps.filledWeight : 1.0);
            // Held past the deadline (this worker was frozen): acquisition took
            // the slot back and may be overwriting it, so nothing read is trusted.
            // The sequencer counts the frame lost.
            if (!queue_->isStillHeld(taken)) {
                queue_->finish(taken);
                return Step::Progress;
            }
            ws_.setFrameTime(in.time);  // this worker's frames are not every frame: extrapolate by their times
            offerOtherWorkersPoses(in.time);
            const IkFrameResult& r = solveIkFrame(problem_, ws_, observed_, targets_, orientations_);
            double* q = outLayout_.upd(*f, Field::QIk);
            for (int i = 0; i < model_.getNumCoordinates(); ++i) q[i] = r.q[i];
            f->rmsError = r.rmsError;
            f->maxError = r.maxError;
            f->totalSquaredError = r.totalSquaredError;
            f->converged = r.converged;
            f->iterations = static_cast<std::uint32_t>(r.iterations);
            f->markersUsed = static_cast<std::uint32_t>(r.markersUsed);
            f->markersRejected = static_cast<std::uint32_t>(r.outliers);
            int sensorsUsed = 0;
            for (Eigen::Index i = 0; i < r.orientationError.size(); ++i) sensorsUsed += std::isfinite(r.orientationError[i]) ? 1 : 0;
            const bool nothingObserved = bind_.markerTasks.empty() && sensorsUsed == 0;  // an IMU-only frame with every sensor missing
            if (r.markersUsed < minMarkers_ || nothingObserved) {  // the solver's guess, not a pose: withheld
                f->flags |= kInvalidPose;
                std::fill(q, q + model_.getNumCoordinates(), std::numeric_limits<double>::quiet_NaN());
                ++stats_.upd().invalidPoses;
            } else if (!poses_.empty()) {
                publishPose(in.time, r.q);
            }
            stats_.upd().outliers += static_cast<std::uint64_t>(r.outliers);
            if (r.outliers) {  // the workspace counts since this process started; the slot, since the run did
                const auto& counts = ws_.getOutlierCounts();
                for (std::size_t i = 0; i < counts.size() && i < static_cast<std::size_t>(kMaxOutlierMarkers); ++i)
                    stats_.upd().outliersByMarker[i] = outliersBefore_[i] + counts[i];
            }
            stats_.upd().resets += r.reset ? 1 : 0;
            f->stamp(Stamp::IkEnd) = monotonicNanos();
        }
        // Publish before giving the queue slot back: a worker killed in between
        // leaves its frame either delivered or still owned (reclaimed, counted).
        out_->publish();
        doorbell_->ring();  // the sequencer sleeps on all workers' rings at once
        queue_->finish(taken);
        return stats_.countPassedOn(end) ? Step::Ended : Step::Progress;
    }

    void finishWithoutEndFrame() override { stats_.finish(); }

private:
    // The newest pose another worker solved before this frame, if newer than this worker's own.
    void offerOtherWorkersPoses(double frameTime) {
        const IkPose* newest = nullptr;
        for (int w = 0; w < static_cast<int>(poses_.size()); ++w) {
            if (w == index_) continue;
            IkPose& candidate = *(newest == otherPose_.get() ? spare_ : otherPose_).get();
            if (poses_[static_cast<std::size_t>(w)].read(candidate) == 0 || !(candidate.time <= frameTime)) continue;  // none yet, or after this frame
            if (!newest || candidate.time > newest->time) newest = &candidate;
        }
        if (newest) ws_.offerWarmStart(newest->getQ(), newest->time);
    }
    void publishPose(double time, const Eigen::VectorXd& q) {
        IkPose& p = poses_[static_cast<std::size_t>(index_)].beginWrite();
        p.time = time;
        std::copy(q.data(), q.data() + q.size(), p.updQ());
        poses_[static_cast<std::size_t>(index_)].endWrite();
    }

    const PipelineConfig& c_;
    const std::atomic<bool>& stop_;
    const int index_;
    const Model model_;
    const IkTaskBinding bind_;
    const OrientationBinding sensors_;
    const IkProblem problem_;
    IkWorkspace ws_;
    const FrameLayout inLayout_, outLayout_;
    Stats stats_;
    // Per marker: the rejections counted before this process (a predecessor's, after a restart).
    const std::vector<std::uint64_t> outliersBefore_{std::begin(stats_.upd().outliersByMarker), std::end(stats_.upd().outliersByMarker)};
    Eigen::Matrix3Xd observed_;
    Eigen::VectorXd targets_;
    std::vector<Eigen::Matrix3d> orientations_;  // per orientation task, R_GS
    // With several workers, each one's latest pose (this worker's own writable), and two buffers to read them into.
    std::vector<LatestValue<IkPose>> poses_;
    std::unique_ptr<IkPose[]> otherPose_ = allocateSized<IkPose>(IkPose::getBytes(static_cast<std::uint32_t>(model_.getNumCoordinates()))),
                              spare_ = allocateSized<IkPose>(IkPose::getBytes(static_cast<std::uint32_t>(model_.getNumCoordinates())));
    Eigen::Matrix3d sensorToGround_;
    // With IMUs and no markers, the orientations alone determine the pose.
    const int minMarkers_ = c_.ik.minMarkers >= 0        ? c_.ik.minMarkers
                            : bind_.markerTasks.empty() ? 0
                                                        : getDefaultMinMarkers(static_cast<int>(bind_.markerTasks.size()));
    std::optional<WorkQueue<FrameHeader>> queue_;
    std::optional<SpscRing<FrameHeader>> out_;
    std::optional<LatestValue<std::uint64_t>> doorbell_;
};

}  // namespace

std::unique_ptr<Stage> makeIkWorker(const StageContext& ctx) { return std::make_unique<IkWorker>(ctx); }

}  // namespace rtmsk::pipeline
