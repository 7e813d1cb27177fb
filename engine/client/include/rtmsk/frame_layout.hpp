#pragma once
// The frames a running pipeline exchanges and publishes, as a reader sees
// them. A frame is a fixed FrameHeader followed by arrays of doubles whose
// lengths are fixed when the pipeline starts, from the model and the driver
// (FrameCounts). Which arrays a channel's frames carry, and where, is its
// FrameLayout; the output ring's layout is published in the "info" segment,
// so a reader never assumes a size. All times are CLOCK_MONOTONIC ns.
#include <cstddef>
#include <cstdint>
#include <memory>

namespace rtmsk::pipeline {

// The time stamps a frame collects on its way, in path order. Adding one
// here sizes every frame, counter and latency table that uses them.
// Scheduled is the frame's device time stamp on this host's clock, when it
// would have arrived with the least delay (plugins/host/clock_alignment.hpp),
// so end-to-end latency counts the jitter a late packet suffered. Arrived is
// when the driver says the data reached this host (a packet's arrival). A
// file replay has neither: both are stamped at Acquired.
// MusclesDone is the muscles stage's (static optimisation); without
// [muscles] the dynamics stage stamps it with IdDone (a zero span).
// ReactionsDone is the joint reactions stage's; without [joint_reactions]
// the stage before it stamps it with its own (a zero span).
enum class Stamp : std::uint32_t { Scheduled, Arrived, Acquired, IkStart, IkEnd, Sequenced, Filtered, IdDone, MusclesDone, ReactionsDone, Count };
inline constexpr std::uint32_t kNumStamps = static_cast<std::uint32_t>(Stamp::Count);
inline constexpr const char* kStampNames[kNumStamps] = {"scheduled", "arrived",  "acquired", "ik_start",     "ik_end",
                                                        "sequenced", "filtered", "id_done",  "muscles_done", "reactions_done"};
// Latency spans: each stamp to the next, then first to last (end to end).
inline constexpr std::uint32_t kNumSpans = kNumStamps;

// kInvalidPose: too few markers to determine the model (fewer than
// ik.min_markers): no pose is published for the frame, its coordinates,
// derivatives, loads and moments are NaN, and the filter starts afresh at
// the next valid frame.
// kStaticOptimizationFailed: the muscles' static optimisation did not converge
// within its iterations for this frame; its activations are the last
// iterate, flagged and counted, never silently kept.
enum FrameFlags : std::uint32_t { kEndOfStream = 1u, kInvalidPose = 2u, kStaticOptimizationFailed = 4u };

struct alignas(64) FrameHeader {
    std::uint64_t sequence;  // acquisition's frame counter
    std::uint32_t flags;
    std::int32_t worker;     // the IK worker that solved it
    double time;             // device time, s
    double rmsError, maxError;  // IK marker error over the markers used, m
    double totalSquaredError;   // sum of squared marker errors, m^2 (OpenSim's total_squared_error)
    std::uint32_t converged, iterations;
    std::uint32_t markersUsed, markersRejected;  // present and kept; rejected as outliers
    std::uint32_t markersFilled;                 // placed by gap filling ([gaps]) rather than seen
    std::uint32_t reserved;
    std::uint64_t stamps[kNumStamps];
    std::uint64_t& stamp(Stamp s) { return stamps[static_cast<std::uint32_t>(s)]; }
    std::uint64_t getStamp(Stamp s) const { return stamps[static_cast<std::uint32_t>(s)]; }
};

// Sizes fixed at start-up.
struct FrameCounts {
    std::uint32_t coordinates = 0, markers = 0, plates = 0, joints = 0;
    std::uint32_t actuators = 0;  // static optimisation's: the muscles, then the reserves (0: muscles off)
    std::uint32_t orientations = 0;  // IMUs tracked (orientation tasks)
    std::uint32_t reactions = 0;     // joint reactions reported ([joint_reactions]; 0: off)
    std::uint32_t contacts = 0;      // knee contact compartments (medial and lateral per knee; 0: none)
    std::uint32_t feet = 0;          // feet followed by gait events ([gait] or predicted loads: right, left; 0: off)
};
// The most a pipeline carries of each. More is a broken driver or a forged
// segment, never a lab; the bounds keep every frame size far from overflow.
inline constexpr std::uint32_t kMaxCoordinates = 100000, kMaxMarkers = 100000, kMaxPlates = 64, kMaxJoints = 100000, kMaxActuators = 100000,
                               kMaxOrientations = 4096, kMaxReactions = 100000, kMaxContacts = 4096, kMaxFeet = 2;

// The arrays a frame may carry after its header.
enum class Field : std::uint32_t {
    Markers,      // 3 per marker task, ground, m; NaN = missing
    Plates,       // 9 per plate: force (N), point (m), torque about it (N m); the ground's load on the subject
    QIk,          // per coordinate: the IK solution before filtering (rad or m)
    Q,            // filtered
    Qd,
    Qdd,
    Tau,          // generalized forces (N m or N)
    PlateLoads,   // 6 per plate, filtered: force and moment about the ground origin
    JointMoment,  // 3 per joint: what the parent applies to the child about the joint centre, child frame, N m
    JointCenter,  // 3 per joint, ground, m
    JointLoads,   // 15 per joint, what the parent applies to the child about the joint centre: force and moment
                  // in the child frame, the same in the parent frame (N, N m), the centre in ground (m)
    Activation,   // per actuator: static optimisation's muscle activations, then the reserves' controls
    ActuatorForce,  // per actuator: the muscles' forces (N), then the reserves' (N m or N)
    Orientations,   // 4 per orientation task: w, x, y, z of the sensor in the sensors' world frame (the driver's); NaN = missing
    PlateBody,      // per plate: the body its load was applied to this frame (index into the model's bodies; -1: none)
    Reactions,      // 9 per joint reaction: force (N), moment (N m) about the point, the point (m), in its frame (OpenSim's JointReaction)
    Contacts,       // per knee compartment: its contact force (N, compressive positive; Labels::contacts names them)
    MarkerFill,     // per marker task: 0 seen, 1 filled by [gaps] (from its body's other markers), 2 missing
    Gait,           // 3 per foot (Labels::feet): 1 in stance, 0 in swing, -1 before its first event; seconds since its
                    // last event was confirmed (-1 before it); 1 when its load is predicted (loads.source = "predicted")
    FootLoads,      // 9 per foot: the ground's load on it when predicted from kinematics: force (N), centre of pressure (m),
                    // free moment (N m), in ground; NaN when not predicted
    PlateEvents,    // 2 per plate: the time (s, the frames' clock) of its last contact's start and of its last contact's
                    // end, each timed to one of the plate's analog samples and confirmed 50 ms after it; NaN before any
    Count
};
inline constexpr std::uint32_t kNumFields = static_cast<std::uint32_t>(Field::Count);
constexpr std::uint32_t fieldBit(Field f) { return 1u << static_cast<std::uint32_t>(f); }

inline std::uint32_t calcFieldLength(Field f, const FrameCounts& c) {
    switch (f) {
        case Field::Markers: return 3 * c.markers;
        case Field::Plates: return 9 * c.plates;
        case Field::PlateLoads: return 6 * c.plates;
        case Field::JointMoment:
        case Field::JointCenter: return 3 * c.joints;
        case Field::JointLoads: return 15 * c.joints;
        case Field::Activation:
        case Field::ActuatorForce: return c.actuators;
        case Field::Orientations: return 4 * c.orientations;
        case Field::PlateBody: return c.plates;
        case Field::Reactions: return 9 * c.reactions;
        case Field::Contacts: return c.contacts;
        case Field::MarkerFill: return c.markers;
        case Field::Gait: return 3 * c.feet;
        case Field::FootLoads: return 9 * c.feet;
        case Field::PlateEvents: return 2 * c.plates;
        default: return c.coordinates;
    }
}

// Where each array of a channel's frame lies. Trivially copyable: it is
// itself published in shared memory.
struct FrameLayout {
    std::uint32_t frameBytes = sizeof(FrameHeader);
    std::uint32_t fields = 0;                 // fieldBit() of each array present
    std::uint32_t offset[kNumFields] = {};    // bytes from the header's start
    std::uint32_t length[kNumFields] = {};    // doubles

    static FrameLayout make(const FrameCounts& counts, std::uint32_t fieldBits) {
        FrameLayout l;
        l.fields = fieldBits;
        std::uint32_t at = sizeof(FrameHeader);
        for (std::uint32_t i = 0; i < kNumFields; ++i) {
            if (!(fieldBits & (1u << i))) continue;
            l.offset[i] = at;
            l.length[i] = calcFieldLength(static_cast<Field>(i), counts);
            at += 8 * l.length[i];
        }
        l.frameBytes = (at + 63) / 64 * 64;
        return l;
    }
    bool has(Field f) const { return fields & fieldBit(f); }
    std::uint32_t getLength(Field f) const { return length[static_cast<std::uint32_t>(f)]; }
    // nullptr when the layout has no such array.
    const double* get(const FrameHeader& frame, Field f) const {
        return has(f) ? reinterpret_cast<const double*>(reinterpret_cast<const char*>(&frame) + offset[static_cast<std::uint32_t>(f)]) : nullptr;
    }
    double* upd(FrameHeader& frame, Field f) const {
        return has(f) ? reinterpret_cast<double*>(reinterpret_cast<char*>(&frame) + offset[static_cast<std::uint32_t>(f)]) : nullptr;
    }
};

// Storage for one run-time-sized value that starts with a T (a frame, the
// info segment), aligned as T: whole Ts covering `bytes`.
template <class T>
std::unique_ptr<T[]> allocateSized(std::size_t bytes) {
    return std::unique_ptr<T[]>(new T[(bytes + sizeof(T) - 1) / sizeof(T)]());
}

// The "info" segment, written once by the supervisor before any stage
// starts. After this header: counts.joints int32 parent indices (the joint
// that moves each joint's parent body, -1 = ground), then textBytes of
// NUL-terminated labels in this order: model name, model file; per
// coordinate its name, unit ("rad", "m"), force label (OpenSim's ID label)
// and force unit ("N m", "N"); per joint its name; per marker task its name;
// per plate the body its load acts on; per actuator its name; per
// orientation task its sensor's name; per joint reaction its name
// (<joint>_on_<body>_in_<frame>); per contact compartment its name
// (<joint>_medial, <joint>_lateral); per foot its name (right, left); per
// stamp its name. `startedNs`
// changes when a pipeline restarts under the same instance name.
struct alignas(64) PipelineInfo {
    static constexpr std::uint32_t kLayoutVersion = 12;  // 12: the plates' contact events (Field::PlateEvents)
    std::uint32_t layoutVersion, numStamps;
    FrameCounts counts;
    std::uint64_t startedNs;
    FrameLayout output;  // the frames of the "output" broadcast ring
    std::uint32_t textBytes, pad;
};

}  // namespace rtmsk::pipeline
