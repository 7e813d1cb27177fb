// recorder: writes every output frame to OpenSim tables as it comes (so a
// crash loses nothing already recorded; recording.hpp) and measures the latency spans
// between the frames' stamps. Off the latency path: it reads the broadcast
// ring like any feedback reader and is lapped, counted, if it falls behind.
// Every frame has a row in ik_marker_errors.sto (OpenSim's columns, then the
// flags) and latency.sto; a frame without a pose (kInvalidPose) has none in
// the motion tables, which hold poses only. With [muscles], the static
// optimisation's activations and forces go beside them (frames with a pose).
#include <cmath>
#include <cstdio>
#include <cstring>
#include <optional>

#include "common/error.hpp"
#include "common/text.hpp"
#include "pipeline/recording.hpp"
#include "algorithm/joint_reaction.hpp"
#include "pipeline/registry.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "trial/ground_reaction_prediction.hpp"
#include "trial/joint_loads.hpp"
#include "trial/ik_tasks.hpp"
#include "shm/broadcast_ring.hpp"
#include "shm/latency_histogram.hpp"

namespace rtmsk::pipeline {

using namespace rtmsk::shm;

namespace {

std::vector<std::string> spanLabels() {
    std::vector<std::string> l;
    for (std::uint32_t k = 0; k < kNumSpans; ++k) l.push_back(std::string(getSpanName(k)) + "_us");
    return l;
}

class Recorder final : public Stage {
public:
    explicit Recorder(const StageContext& ctx)
        : c_(ctx.config), fedInProcess_(ctx.fedInProcess), labels_(ctx.plan.labels), layout_(makeChannelLayout(channel::kOutput, ctx.plan.counts)),
          stats_(c_, "recorder", -1), dir_((prepareOutputDirectory(c_.output.directory), c_.output.directory + "/")),
          toDegrees_(scaleToDegrees(labels_)), unit_(labels_.coordinates.size(), 1.0), one_(kNumSpans, 1.0),
          ik_(dir_ + "ik.mot", "Coordinates", labels_.coordinates, true), q_(dir_ + "q.mot", "Coordinates", labels_.coordinates, true),
          qd_(dir_ + "qdot.sto", "Speeds", labels_.coordinates, true), qdd_(dir_ + "qddot.sto", "Accelerations", labels_.coordinates, true),
          tau_(dir_ + "tau.sto", "Inverse Dynamics Generalized Forces", labels_.forces, false),
          latency_(dir_ + "latency.sto", "Stage latencies", spanLabels(), false),
          errors_(dir_ + "ik_marker_errors.sto", "Model Marker Errors from IK", getMarkerErrorLabels(), false),
          model_(loadOsimModel(ctx.plan.getModelFile())), jointScale_(makeJointLoadScale(model_, c_.output.jointLoads, c_.output.heightM)),
          jointLoads_(dir_ + "joint_loads.sto", "Joint Loads", getJointLoadLabels(model_), false), jointLoadScale_(getJointLoadColumnScales(jointScale_, model_.joints.size())),
          errorScale_(kMarkerErrorValues, 1.0), frame_(allocateSized<FrameHeader>(layout_.frameBytes)) {
        if (!labels_.actuators.empty()) {  // [muscles]: OpenSim's static optimisation tables
            activation_.emplace(dir_ + "StaticOptimization_activation.sto", "Static Optimization", labels_.actuators, false);
            actuatorForce_.emplace(dir_ + "StaticOptimization_force.sto", "Static Optimization", labels_.actuators, false);
            actuatorScale_.assign(labels_.actuators.size(), 1.0);
            tables_.push_back(&*activation_), tables_.push_back(&*actuatorForce_);
        }
        if (!labels_.reactions.empty()) {  // [joint_reactions]: OpenSim's JointReaction table
            std::vector<std::string> columns;
            for (const std::string& r : labels_.reactions)
                for (const char* suffix : kReactionColumnSuffixes) columns.push_back(r + suffix);
            reactions_.emplace(dir_ + "JointReaction_ReactionLoads.sto", "Joint Reaction Loads", columns, false);
            reactionScale_.assign(columns.size(), 1.0);
            tables_.push_back(&*reactions_);
        }
        if (!labels_.contacts.empty()) {  // knee contact, medial and lateral compartments
            contacts_.emplace(dir_ + "knee_contact.sto", "Knee Contact Forces", labels_.contacts, false);
            contactScale_.assign(labels_.contacts.size(), 1.0);
            tables_.push_back(&*contacts_);
        }
        if (!labels_.feet.empty()) {  // [gait]: each foot's state; with predicted loads, OpenSim's GRF .mot
            std::vector<std::string> columns;
            for (const std::string& foot : labels_.feet)
                for (const char* q : {"_stance", "_since_event_s", "_predicted"}) columns.push_back(foot + q);
            gait_.emplace(dir_ + "gait.sto", "Gait", columns, false);
            gaitScale_.assign(columns.size(), 1.0);
            tables_.push_back(&*gait_);
            if (c_.loads.predictsAny()) {
                footLoads_.emplace(dir_ + "predicted_grf.mot", "predicted_grf", getFootLoadLabels(), false);
                footLoadScale_.assign(18, 1.0);
                tables_.push_back(&*footLoads_);
            }
        }
        if (!labels_.plateBodies.empty()) {  // each plate's last contact, as acquisition timed it (Field::PlateEvents)
            std::vector<std::string> columns;
            for (std::size_t p = 0; p < labels_.plateBodies.size(); ++p)
                for (const char* q : {"_contact_start_s", "_contact_end_s"}) columns.push_back("plate" + std::to_string(p + 1) + q);
            plateEvents_.emplace(dir_ + "plate_events.sto", "Plate contacts", columns, false);
            plateEventScale_.assign(columns.size(), 1.0);
            plateEventRow_.assign(columns.size(), -1.0);
            tables_.push_back(&*plateEvents_);
        }
        in_.emplace(BroadcastRing<FrameHeader>::attachReader(c_.instance, channel::kOutput, Access::ReadOnly, layout_.frameBytes));
        stats_.publish();  // ready: attached before any frame is produced
    }

    Step step() override {
        FrameHeader& f = frame_[0];
        if (fedInProcess_ ? in_->tryRead(f) != ReadStatus::Ok : !in_->read(f, WaitStrategy::Blocking, soon())) {
            flushIfDue();  // rows held through a pause reach the disk too
            idleBeat(stats_, fedInProcess_);
            return Step::Idle;
        }
        if (f.flags & kEndOfStream) return finish();
        if (!first_ && f.sequence <= lastSequence_) ++stats_.upd().lost;  // never expected: out of order
        first_ = false;
        lastSequence_ = f.sequence;
        lastTime_ = f.time;
        const bool valid = !(f.flags & kInvalidPose);
        if (valid) {
            ik_.append(f.time, layout_.get(f, Field::QIk), toDegrees_);
            q_.append(f.time, layout_.get(f, Field::Q), toDegrees_);
            qd_.append(f.time, layout_.get(f, Field::Qd), toDegrees_);
            qdd_.append(f.time, layout_.get(f, Field::Qdd), toDegrees_);
            tau_.append(f.time, layout_.get(f, Field::Tau), unit_);
            jointLoads_.append(f.time, layout_.get(f, Field::JointLoads), jointLoadScale_);
            if (activation_) {
                activation_->append(f.time, layout_.get(f, Field::Activation), actuatorScale_);
                actuatorForce_->append(f.time, layout_.get(f, Field::ActuatorForce), actuatorScale_);
            }
            if (reactions_) reactions_->append(f.time, layout_.get(f, Field::Reactions), reactionScale_);
            if (contacts_) contacts_->append(f.time, layout_.get(f, Field::Contacts), contactScale_);
            if (gait_) gait_->append(f.time, layout_.get(f, Field::Gait), gaitScale_);
            if (footLoads_) {
                // A foot not predicted this frame ("auto": a plate carries it) has no predicted load: 0, so OpenSim can apply the file.
                const double* v = layout_.get(f, Field::FootLoads);
                for (std::size_t k = 0; k < footLoadRow_.size(); ++k) footLoadRow_[k] = std::isfinite(v[k]) ? v[k] : 0.0;
                footLoads_->append(f.time, footLoadRow_.data(), footLoadScale_);
            }
            rmsSum_ += f.rmsError;
            ++rmsCount_;
        }
        if (plateEvents_) {  // measured: every frame, posed or not; -1 before a plate's first contact (a table holds numbers only)
            const double* v = layout_.get(f, Field::PlateEvents);
            for (std::size_t k = 0; k < plateEventRow_.size(); ++k) plateEventRow_[k] = std::isfinite(v[k]) ? v[k] : -1.0;
            plateEvents_->append(f.time, plateEventRow_.data(), plateEventScale_);
        }
        double errors[kMarkerErrorValues];
        fillMarkerErrorRow(f.totalSquaredError, f.rmsError, f.maxError, f.converged != 0, static_cast<int>(f.markersUsed),
                           static_cast<int>(f.markersRejected), valid, static_cast<int>(f.markersFilled), errors);
        errors_.append(f.time, errors, errorScale_);
        double us[kNumSpans];
        for (std::uint32_t k = 0; k < kNumSpans; ++k) {
            const std::uint64_t span = k + 1 < kNumSpans ? f.stamps[k + 1] - f.stamps[k] : f.stamps[kNumStamps - 1] - f.stamps[0];
            histograms_[k].record(span);
            us[k] = 1e-3 * static_cast<double>(span);
        }
        latency_.append(f.time, us, one_);
        flushIfDue();
        if (!stats_.upd().firstAcquiredNs) stats_.upd().firstAcquiredNs = f.stamps[0];
        stats_.upd().lastDoneNs = f.stamps[kNumStamps - 1];
        ++stats_.upd().framesIn;
        if ((stats_.upd().framesIn & 63) == 0) {  // live figures for rtmsk top
            updatePercentiles();
            stats_.upd().markerRmsNm = rmsCount_ ? static_cast<std::uint64_t>(1e9 * rmsSum_ / rmsCount_) : kNoMarkerRms;
            rmsSum_ = 0;
            rmsCount_ = 0;
        }
        stats_.publishIfDue();
        return Step::Progress;
    }

    void finishWithoutEndFrame() override { finish(); }

private:
    static std::vector<double> scaleToDegrees(const Labels& l) {
        std::vector<double> s;
        for (const auto& unit : l.coordinateUnits) s.push_back(unit == "rad" ? 180.0 / M_PI : 1.0);
        return s;
    }
    // All tables at once, so a killed recorder leaves them ending at the same frame.
    void flushIfDue() {
        const std::uint64_t now = monotonicNanos();
        if (now - lastFlushNs_ < kFlushEveryNs) return;
        for (StreamingTable* t : tables_)
            if (!t->flush())
                // Said at once (the supervisor stops the run and completes the tables from what reached the disk).
                throw Error("recording failed: writing " + t->getPath() + ".partial failed (" + std::strerror(errno) + ") at t = " +
                            text::formatShortest(lastTime_) + " s; the run stops, its tables complete up to the last row that reached the disk");
        lastFlushNs_ = now;
    }
    void updatePercentiles() {
        for (std::uint32_t k = 0; k < kNumSpans; ++k) {
            stats_.upd().p50[k] = histograms_[k].getPercentile(0.5);
            stats_.upd().p99[k] = histograms_[k].getPercentile(0.99);
            stats_.upd().p999[k] = histograms_[k].getPercentile(0.999);
            stats_.upd().max[k] = histograms_[k].getMax();
        }
    }
    Step finish() {
        for (StreamingTable* t : tables_) t->finish();
        stats_.upd().dropped = in_->getLost();  // frames this reader was lapped on
        updatePercentiles();
        stats_.upd().framesOut = stats_.upd().framesIn;
        stats_.finish();
        return Step::Ended;
    }

    const PipelineConfig& c_;
    const bool fedInProcess_;
    const Labels labels_;
    const FrameLayout layout_;
    Stats stats_;
    const std::string dir_;
    const std::vector<double> toDegrees_, unit_, one_;
    StreamingTable ik_, q_, qd_, qdd_, tau_, latency_, errors_;
    const Model model_;
    const JointLoadScale jointScale_;
    StreamingTable jointLoads_;
    const std::vector<double> jointLoadScale_;  // per column of joint_loads.sto
    const std::vector<double> errorScale_;
    std::optional<StreamingTable> activation_, actuatorForce_;  // [muscles] enabled only
    std::optional<StreamingTable> reactions_, contacts_;        // [joint_reactions] only
    std::vector<double> reactionScale_, contactScale_;
    std::optional<StreamingTable> plateEvents_;       // plates only
    std::optional<StreamingTable> gait_, footLoads_;  // [gait]; loads.source = "predicted"
    std::vector<double> gaitScale_, footLoadScale_, plateEventScale_, plateEventRow_, footLoadRow_ = std::vector<double>(18);
    // Every table of this run, flushed and finished together.
    std::vector<StreamingTable*> tables_{&ik_, &q_, &qd_, &qdd_, &tau_, &latency_, &errors_, &jointLoads_};
    static constexpr std::uint64_t kFlushEveryNs = 100'000'000;
    std::uint64_t lastFlushNs_ = 0;
    std::vector<double> actuatorScale_;
    double rmsSum_ = 0, lastTime_ = 0;
    int rmsCount_ = 0;
    LatencyHistogram histograms_[kNumSpans];
    std::unique_ptr<FrameHeader[]> frame_;
    std::optional<BroadcastRing<FrameHeader>> in_;
    std::uint64_t lastSequence_ = 0;
    bool first_ = true;
};

}  // namespace

std::unique_ptr<Stage> makeRecorder(const StageContext& ctx) { return std::make_unique<Recorder>(ctx); }

}  // namespace rtmsk::pipeline
