// acquisition: reads the driver, checks each sample at the ABI boundary
// (plugins/host/sample_check.hpp), orders its markers as the IK tasks want
// them, and queues one frame per sample for the IK workers. The one place
// frames are dropped: when IK cannot keep up, the newest frame is not queued
// (so latency stays bounded) and is counted. Each plate's contacts are
// found here, at every analog sample the driver delivers (ABI 1.4; one per
// frame from a driver that delivers none), by the detector offline tools use.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <optional>

#include "common/error.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "pipeline/registry.hpp"
#include "plugins/host/clock_alignment.hpp"
#include "plugins/host/driver_host.hpp"
#include "plugins/host/sample_check.hpp"
#include "shm/work_queue.hpp"
#include "trial/gait_events.hpp"
#include "trial/marker_clusters.hpp"

namespace rtmsk::pipeline {

using namespace rtmsk::shm;

namespace {

class Acquisition final : public Stage {
public:
    explicit Acquisition(const StageContext& ctx)
        : c_(ctx.config), stop_(ctx.stopRequested), driver_(c_.driver.plugin),
          layout_(makeChannelLayout(channel::kMarkers, ctx.plan.counts)), stats_(c_, "acquisition", -1) {
        for (const auto& [k, v] : c_.driver.options) driver_.configure(k, v);
        const rtmsk_driver_info& info = driver_.start();
        const Model model = loadOsimModel(ctx.plan.getModelFile());
        const IkTaskBinding bind = bindDriverMarkers(ctx.plan, model, driver_.getMarkerNames());
        // The supervisor sized every frame from the driver as it was then; a
        // device that changed since must not be read into those frames.
        std::vector<std::string> tasks;
        for (const auto& t : bind.markerTasks) tasks.push_back(model.markers[static_cast<std::size_t>(t.marker)].name);
        const OrientationBinding sensors = bindDriverOrientations(ctx.plan, model, driver_.getOrientationNames());
        if (tasks != ctx.plan.labels.markers || info.num_plates != ctx.plan.counts.plates || sensors.names != ctx.plan.labels.orientations)
            throw Error("driver plugin " + c_.driver.plugin + " now delivers " + std::to_string(tasks.size()) + " marker tasks, " +
                        std::to_string(info.num_plates) + " plates and " + std::to_string(sensors.names.size()) +
                        " orientations, but the pipeline was sized for " + std::to_string(ctx.plan.labels.markers.size()) + ", " +
                        std::to_string(ctx.plan.counts.plates) + " and " + std::to_string(ctx.plan.labels.orientations.size()) +
                        " when it started");
        source_ = bind.sourceMarker;
        sensorSource_ = sensors.driverSensor;
        numPlateValues_ = 9 * info.num_plates;
        up_ = -model.gravity.normalized();
        contacts_.assign(info.num_plates, PlateContactDetector{});
        lastContact_.assign(2 * std::size_t{info.num_plates}, std::numeric_limits<double>::quiet_NaN());
        check_.emplace(info.num_markers, info.num_plates, info.num_orientations);
        if (c_.gaps.enabled) {  // [gaps]: the marker tasks' clusters, by the bodies the model fixes them to
            gaps_.emplace(makeGapFillProblem(bindMarkerClusters(model, tasks), static_cast<int>(tasks.size()), c_.gaps.settings));
            gapData_.emplace(*gaps_);
            fill_.assign(tasks.size(), MarkerFill::Observed);
        }
        queue_.emplace(WorkQueue<FrameHeader>::attach(c_.instance, channel::kMarkers, layout_.frameBytes));
        queue_->setHoldDeadline(static_cast<std::uint64_t>(c_.ik.deadlineMs * 1e6));
    }

    Step step() override {
        if (stop_.load()) return sendEnd();
        const int rc = driver_.read(sample_, static_cast<std::int64_t>(kPollNs));
        reportStatusChange();
        if (rc == RTMSK_READ_END) return sendEnd();
        if (rc != RTMSK_READ_SAMPLE) {
            stats_.publish();
            return Step::Idle;
        }
        const std::uint64_t now = monotonicNanos();
        ++stats_.upd().framesIn;
        stats_.upd().deviceLost = sample_.lost_frames;
        const bool accepted = check_->accept(sample_);
        stats_.upd().badSamples = check_->getFaults().badSamples;
        stats_.upd().badValues = check_->getFaults().badValues;
        stats_.upd().timeFaults = check_->getFaults().timeFaults;
        if (!accepted) {
            stats_.publish();
            return Step::Progress;
        }
        if (FrameHeader* f = queue_->tryClaim()) {
            *f = FrameHeader{};
            f->sequence = sequence_++;
            f->time = sample_.device_time_s;
            f->stamp(Stamp::Acquired) = now;
            // A driver's arrival from the future (another clock) would make a negative span: not trusted.
            const bool live = sample_.arrival_ns && sample_.arrival_ns <= now;
            f->stamp(Stamp::Arrived) = live ? sample_.arrival_ns : now;
            f->stamp(Stamp::Scheduled) = f->getStamp(Stamp::Arrived);
            if (live) {
                clock_.update(sample_.device_time_s, sample_.arrival_ns);
                // The fitted floor lags a changing delay by up to a block: never later than the arrival.
                f->stamp(Stamp::Scheduled) = std::min(clock_.calcHostNs(sample_.device_time_s), sample_.arrival_ns);
                stats_.upd().clockDriftPpb = static_cast<std::int64_t>(std::llround(clock_.getDriftPpm() * 1e3));
                stats_.upd().clockResets = clock_.getResets();
            }
            double* markers = layout_.upd(*f, Field::Markers);
            const double* checkedMarkers = check_->getMarkers();
            for (std::size_t i = 0; i < source_.size(); ++i)
                for (std::size_t a = 0; a < 3; ++a) markers[3 * i + a] = checkedMarkers[3 * static_cast<std::size_t>(source_[i]) + a];
            fillGaps(*f, markers);
            double* plates = layout_.upd(*f, Field::Plates);
            for (std::uint32_t k = 0; k < numPlateValues_; ++k) plates[k] = check_->getPlates()[k];
            trackPlateContacts(*f);
            double* orientations = layout_.upd(*f, Field::Orientations);
            for (std::size_t i = 0; i < sensorSource_.size(); ++i) {
                for (std::size_t a = 0; a < 4; ++a) orientations[4 * i + a] = check_->getOrientations()[4 * static_cast<std::size_t>(sensorSource_[i]) + a];
                if (std::isnan(orientations[4 * i])) ++stats_.upd().imuDropouts;
            }
            ++stats_.upd().framesOut;
            // Counted before it is handed on: killed in between, the frame is
            // in flight (counted, never recorded), never recorded uncounted.
            stats_.publish();
            queue_->publish();
            return Step::Progress;
        }
        ++stats_.upd().dropped;
        // Every frame: if this stage dies, its counts are what the summary balances against.
        stats_.publish();
        return Step::Progress;
    }

private:
    // [rt] [gaps]: the frame's missing markers placed from their bodies' others, each marked (Field::MarkerFill) and counted.
    void fillGaps(FrameHeader& f, double* markers) {
        double* marks = layout_.upd(f, Field::MarkerFill);
        if (!gaps_) {
            for (std::size_t i = 0; i < source_.size(); ++i) marks[i] = std::isnan(markers[3 * i]) ? 2.0 : 0.0;
            return;
        }
        Eigen::Map<Eigen::Matrix3Xd> positions(markers, 3, static_cast<Eigen::Index>(source_.size()));
        fillMarkerGaps(*gaps_, *gapData_, f.time, positions, fill_.data());
        for (std::size_t i = 0; i < source_.size(); ++i) {
            marks[i] = static_cast<double>(fill_[i]);
            f.markersFilled += fill_[i] == MarkerFill::Filled ? 1 : 0;
        }
        stats_.upd().gapsFilled = gapData_->getCounts().filled;
        stats_.upd().gapsUnfilled = gapData_->getCounts().unfilled;
    }

    // [rt] Each plate's contacts (Field::PlateEvents): its every sample of
    // this frame, each at its own time, or the frame's load alone.
    void trackPlateContacts(FrameHeader& f) {
        const std::uint32_t count = check_->getPlateSampleCount();
        const std::size_t plates = contacts_.size();
        for (std::size_t p = 0; p < plates; ++p) {
            GaitEvent event;
            const auto feed = [&](double time, const double* load) {
                if (contacts_[p].update(time, Eigen::Map<const Eigen::Vector3d>(load).dot(up_), static_cast<int>(p), event))
                    lastContact_[2 * p + (event.type == GaitEventType::HeelStrike ? 0 : 1)] = event.time;
            };
            if (count > 0)
                for (std::uint32_t k = 0; k < count; ++k)
                    feed(sample_.device_time_s - (count - 1 - k) * check_->getPlateSampleIntervalS(),
                         check_->getPlateSamples() + 9 * (std::size_t{k} * plates + p));
            else if (check_->isPlateValid(static_cast<std::uint32_t>(p)))  // a refused load (no load) is no contact's end
                feed(sample_.device_time_s, check_->getPlates() + 9 * p);
        }
        std::copy(lastContact_.begin(), lastContact_.end(), layout_.upd(f, Field::PlateEvents));
    }

    // A live driver says when it waits for its device and when it streams
    // again; printed once per change, never per frame.
    void reportStatusChange() {
        const char* status = driver_.getStatus();
        if (!status || std::strncmp(status, lastStatus_, sizeof lastStatus_ - 1) == 0) return;
        std::snprintf(lastStatus_, sizeof lastStatus_, "%s", status);
        std::fprintf(stderr, "acquisition: %s\n", lastStatus_);
    }

    // One end-of-stream frame per worker: each worker stops after taking one.
    Step sendEnd() {
        driver_.stop();
        for (int w = 0; w < c_.ik.workers; ++w) {
            FrameHeader* f = claimUnlessStopping(*queue_, getHotWait(c_), stop_);
            if (!f) break;  // no worker takes frames any more: they end when they see us gone
            *f = FrameHeader{};
            f->flags = kEndOfStream;
            f->sequence = sequence_;
            queue_->publish();
        }
        stats_.upd().lost = queue_->getReclaimed();
        stats_.finish();
        return Step::Ended;
    }

    const PipelineConfig& c_;
    const std::atomic<bool>& stop_;
    plugins::DriverHost driver_;
    const FrameLayout layout_;
    Stats stats_;
    std::optional<WorkQueue<FrameHeader>> queue_;
    std::optional<plugins::SampleCheck> check_;
    plugins::ClockAlignment clock_;
    std::vector<int> source_;        // per marker task: the driver's marker index
    std::vector<int> sensorSource_;  // per orientation task: the driver's sensor
    std::uint32_t numPlateValues_ = 0;
    Eigen::Vector3d up_ = Eigen::Vector3d::UnitY();
    std::vector<PlateContactDetector> contacts_;  // per plate
    std::vector<double> lastContact_;             // per plate: its last contact's start and end (s)
    std::optional<GapFillProblem> gaps_;  // [gaps] on
    std::optional<GapFillData> gapData_;
    std::vector<MarkerFill> fill_;  // per marker task, this frame
    std::uint64_t sequence_ = 0;
    rtmsk_driver_sample sample_{};
    char lastStatus_[256] = {};
};

}  // namespace

std::unique_ptr<Stage> makeAcquisition(const StageContext& ctx) { return std::make_unique<Acquisition>(ctx); }

}  // namespace rtmsk::pipeline
