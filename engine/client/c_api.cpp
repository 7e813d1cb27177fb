// The C API over rtmsk::client::Reader; no exception crosses it.
#include <cstddef>
#include <cstdio>
#include <cstring>

#include "rtmsk/client.h"
#include "rtmsk/reader.hpp"

struct rtmsk_client {
    rtmsk::client::Reader reader;
};

namespace {
const char* at(const std::vector<std::string>& v, std::uint32_t i) { return i < v.size() ? v[i].c_str() : nullptr; }

int fill(const rtmsk_client* c, const rtmsk::client::Frame* f, rtmsk_client_frame* out) {
    if (!f) return RTMSK_CLIENT_TIMEOUT;
    // The first layout ended at plate_loads; what was appended is filled where the caller's struct has room.
    constexpr std::size_t kFirstSize = offsetof(rtmsk_client_frame, plate_loads) + sizeof(const double*);
    if (!out || out->struct_size < kFirstSize) return RTMSK_CLIENT_ERROR;
    using rtmsk::pipeline::Field;
    const auto& l = c->reader.getLabels();
    const auto& layout = c->reader.getLayout();
    out->sequence = f->sequence;
    out->time = f->time;
    out->num_stamps = rtmsk::pipeline::kNumStamps;
    out->stamps_ns = f->stamps;
    out->num_coordinates = static_cast<std::uint32_t>(l.coordinates.size());
    out->num_joints = static_cast<std::uint32_t>(l.joints.size());
    out->num_plates = static_cast<std::uint32_t>(l.getNumPlates());
    out->converged = f->converged;
    out->q_ik = layout.get(*f, Field::QIk);
    out->q = layout.get(*f, Field::Q);
    out->qd = layout.get(*f, Field::Qd);
    out->qdd = layout.get(*f, Field::Qdd);
    out->tau = layout.get(*f, Field::Tau);
    out->joint_moment = layout.get(*f, Field::JointMoment);
    out->joint_center = layout.get(*f, Field::JointCenter);
    out->plate_loads = layout.get(*f, Field::PlateLoads);
    if (out->struct_size >= offsetof(rtmsk_client_frame, marker_error_max) + sizeof(double)) {
        out->valid = (f->flags & rtmsk::pipeline::kInvalidPose) ? 0 : 1;
        out->markers_used = f->markersUsed;
        out->markers_rejected = f->markersRejected;
        out->marker_error_rms = f->rmsError;
        out->marker_error_max = f->maxError;
    }
    if (out->struct_size >= offsetof(rtmsk_client_frame, actuator_force) + sizeof(const double*)) {
        out->num_actuators = static_cast<std::uint32_t>(l.actuators.size());
        out->muscles_converged = (f->flags & rtmsk::pipeline::kStaticOptimizationFailed) ? 0 : 1;
        out->activation = layout.get(*f, Field::Activation);
        out->actuator_force = layout.get(*f, Field::ActuatorForce);
    }
    if (out->struct_size >= offsetof(rtmsk_client_frame, contacts) + sizeof(const double*)) {
        out->num_reactions = static_cast<std::uint32_t>(l.reactions.size());
        out->reactions = layout.get(*f, Field::Reactions);
        out->num_contacts = static_cast<std::uint32_t>(l.contacts.size());
        out->contacts = layout.get(*f, Field::Contacts);
    }
    if (out->struct_size >= offsetof(rtmsk_client_frame, end_of_stream) + sizeof(std::uint32_t))
        out->end_of_stream = (f->flags & rtmsk::pipeline::kEndOfStream) ? 1 : 0;
    if (out->struct_size >= offsetof(rtmsk_client_frame, marker_fill) + sizeof(const double*)) {
        out->markers_filled = f->markersFilled;
        out->marker_fill = layout.get(*f, Field::MarkerFill);
    }
    if (out->struct_size >= offsetof(rtmsk_client_frame, foot_loads) + sizeof(const double*)) {
        out->num_feet = static_cast<std::uint32_t>(l.feet.size());
        out->gait = layout.get(*f, Field::Gait);
        out->foot_loads = layout.get(*f, Field::FootLoads);
    }
    return RTMSK_CLIENT_FRAME;
}
}  // namespace

extern "C" {

rtmsk_client* rtmsk_client_open(const char* instance, char* error, size_t size) {
    try {
        return new rtmsk_client{rtmsk::client::Reader(instance ? instance : "")};
    } catch (const std::exception& e) {
        if (error && size) std::snprintf(error, size, "%s", e.what());
        return nullptr;
    }
}
void rtmsk_client_close(rtmsk_client* c) { delete c; }

const char* rtmsk_client_model_name(const rtmsk_client* c) { return c->reader.getLabels().modelName.c_str(); }
uint32_t rtmsk_client_num_coordinates(const rtmsk_client* c) { return static_cast<uint32_t>(c->reader.getLabels().coordinates.size()); }
const char* rtmsk_client_coordinate_name(const rtmsk_client* c, uint32_t i) { return at(c->reader.getLabels().coordinates, i); }
const char* rtmsk_client_coordinate_unit(const rtmsk_client* c, uint32_t i) { return at(c->reader.getLabels().coordinateUnits, i); }
const char* rtmsk_client_force_name(const rtmsk_client* c, uint32_t i) { return at(c->reader.getLabels().forces, i); }
const char* rtmsk_client_force_unit(const rtmsk_client* c, uint32_t i) { return at(c->reader.getLabels().forceUnits, i); }
uint32_t rtmsk_client_num_joints(const rtmsk_client* c) { return static_cast<uint32_t>(c->reader.getLabels().joints.size()); }
const char* rtmsk_client_joint_name(const rtmsk_client* c, uint32_t i) { return at(c->reader.getLabels().joints, i); }
uint32_t rtmsk_client_num_stamps(const rtmsk_client* c) { return static_cast<uint32_t>(c->reader.getLabels().stamps.size()); }
const char* rtmsk_client_stamp_name(const rtmsk_client* c, uint32_t i) { return at(c->reader.getLabels().stamps, i); }
uint32_t rtmsk_client_num_plates(const rtmsk_client* c) { return static_cast<uint32_t>(c->reader.getLabels().plateBodies.size()); }
const char* rtmsk_client_plate_body(const rtmsk_client* c, uint32_t i) { return at(c->reader.getLabels().plateBodies, i); }
uint32_t rtmsk_client_num_actuators(const rtmsk_client* c) { return static_cast<uint32_t>(c->reader.getLabels().actuators.size()); }
const char* rtmsk_client_actuator_name(const rtmsk_client* c, uint32_t i) { return at(c->reader.getLabels().actuators, i); }
uint32_t rtmsk_client_num_reactions(const rtmsk_client* c) { return static_cast<uint32_t>(c->reader.getLabels().reactions.size()); }
const char* rtmsk_client_reaction_name(const rtmsk_client* c, uint32_t i) { return at(c->reader.getLabels().reactions, i); }
int rtmsk_client_find_reaction(const rtmsk_client* c, const char* name) { return c->reader.getLabels().findReaction(name ? name : ""); }
uint32_t rtmsk_client_num_contacts(const rtmsk_client* c) { return static_cast<uint32_t>(c->reader.getLabels().contacts.size()); }
const char* rtmsk_client_contact_name(const rtmsk_client* c, uint32_t i) { return at(c->reader.getLabels().contacts, i); }
uint32_t rtmsk_client_num_feet(const rtmsk_client* c) { return static_cast<uint32_t>(c->reader.getLabels().feet.size()); }
const char* rtmsk_client_foot_name(const rtmsk_client* c, uint32_t i) { return at(c->reader.getLabels().feet, i); }
int rtmsk_client_find_contact(const rtmsk_client* c, const char* name) { return c->reader.getLabels().findContact(name ? name : ""); }
int rtmsk_client_find_coordinate(const rtmsk_client* c, const char* name) { return c->reader.getLabels().findCoordinate(name ? name : ""); }
int rtmsk_client_find_joint(const rtmsk_client* c, const char* name) { return c->reader.getLabels().findJoint(name ? name : ""); }

int rtmsk_client_wait(rtmsk_client* c, rtmsk_client_frame* frame, int64_t timeoutNs) {
    try {
        return fill(c, c->reader.waitNext(std::chrono::nanoseconds(timeoutNs)), frame);
    } catch (const std::exception&) {
        return RTMSK_CLIENT_ERROR;
    }
}
int rtmsk_client_poll_latest(rtmsk_client* c, rtmsk_client_frame* frame) {
    try {
        return fill(c, c->reader.pollLatest(), frame);
    } catch (const std::exception&) {
        return RTMSK_CLIENT_ERROR;
    }
}
uint64_t rtmsk_client_missed(const rtmsk_client* c) { return c->reader.getMissed(); }
int rtmsk_client_is_running(const rtmsk_client* c) { return c->reader.isRunning() ? 1 : 0; }

}  // extern "C"
