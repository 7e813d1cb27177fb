#pragma once
// The pipeline's configuration file (TOML). Every invalid entry is refused
// with its key and the reason.
#include <array>
#include <limits>
#include <map>
#include <string>
#include <vector>

namespace rtmsk::pipeline {

inline constexpr int kMaxIkWorkers = 16;

inline constexpr const char* kAutoPlateBody = "auto";

struct PipelineConfig {
    std::string file;
    std::string instance = "rtmsk";
    std::string modelFile;
    std::string ikTasksFile;  // optional OpenSim IK task set
    double ikAccuracy = 1e-5;
    double ikConstraintWeight = std::numeric_limits<double>::infinity();  // inf: couplers exact
    int ikWorkers = 1;
    // Marker outliers (ik.hpp, IkSettings): a marker farther from where the
    // solved pose puts it than outlier_distance_m, or than
    // outlier_median_factor times the frame's median residual, is dropped from
    // the frame and the frame solved again.
    double ikOutlierDistance = std::numeric_limits<double>::infinity();
    double ikOutlierMedianFactor = 10;
    // A frame an IK worker holds longer than this (frozen, swapped out) is
    // taken from it so the queue goes on; it is counted lost.
    double ikDeadlineMs = 200;
    // A frame with fewer markers than this is too few to determine the model:
    // flagged kInvalidPose, no pose published. -1: half the marker tasks, at least 3.
    int ikMinMarkers = -1;
    double cutoffHz = 6.0;  // one cut-off for kinematics and kinetics (mismatched cut-offs make moment artefacts)
    std::string driverPlugin;  // a path (relative ones resolved against the file), or a bare plugin name
    std::map<std::string, std::string> driverOptions;
    // The body each plate's load acts on (loads.bodies); with loads.bodies =
    // "auto" none: each plate's load goes to the foot nearest its line of
    // action at each contact (stages/dynamics.cpp).
    std::vector<std::string> plateBodies;
    bool autoPlateBodies = false;  // the info segment then names each plate's body kAutoPlateBody
    double minPlateLoadN = 0;  // loads.min_load_n: a plate pushing less than this along "up" is not applied; 0: every load is
    // [muscles]: static optimisation after inverse dynamics, each frame.
    bool musclesEnabled = false;
    std::string reservesFile;       // muscles.reserves: reserve actuators (an OpenSim force set file), beside the model's own
    double activationExponent = 2;  // muscles.activation_exponent
    bool useMusclePhysiology = true;  // muscles.use_muscle_physiology
    // [imu]: a driver's orientations (ABI 1.2) are tracked by the model's IMUs
    // of the same names (a calibrated model: rtmsk imu place). imu.sensor_to_opensim:
    // space-fixed X, Y, Z angles (rad) taking the sensors' world frame to
    // OpenSim's ground, as OpenSense's sensor_to_opensim_rotations.
    std::array<double, 3> imuSensorToOpenSim{0, 0, 0};
    // imu.calibrate_frames: a static phase of this many samples before IK
    // streams (0: the model is calibrated already). Each sensor's mean
    // orientation places it, as OpenSense's IMUPlacer does, with heading
    // correction from imu.base_imu along imu.heading_axis (both or neither);
    // the calibrated model (<output>/calibrated_model.osim) is what every stage loads.
    int imuCalibrateFrames = 0;
    std::string imuBase, imuHeadingAxis;
    std::string outputDirectory = "rtmsk-out";
    std::string jointLoadsNormalize = "none";  // output.joint_loads: none, mass, mass-height (tools/id_tool.hpp)
    double heightM = 0;                        // output.height_m, for mass-height
    // layout.processes: the chains of consecutive stages that share a process
    // (registry.hpp ProcessSpec); every stage not named runs alone. A name
    // ("isolated", "fused", "fused_with_recorder", "fused_with_ik") or a list such as
    // ["sequencer+filter+dynamics"]. A file without the key gets
    // getDefaultLayout(), the README's measured best; a configuration built in
    // code starts isolated (no chains) until it names chains.
    std::string layoutName = "isolated";  // the name, or "custom" for a list
    std::vector<std::vector<std::string>> chains;
    // The worker goes on with its frame itself (one hand-off fewer; with
    // several, the one that finished the next frame), unless [cpus] pins
    // the stages after it apart ("fused": they share a process of their own).
    static const char* getDefaultLayout(const PipelineConfig& c);
    std::uint32_t channelCapacity = 1024;
    double sequencerWaitMs = 100;  // a frame still missing after this is declared lost
    // Pinning, per stage role (`cpus.<role>`): a stage with several instances
    // takes the list round-robin. No entry = not pinned.
    std::map<std::string, std::vector<int>> cpus;
    int getCpu(const std::string& role, int index) const;  // -1 = not pinned
    int fifoPriority = 0;  // SCHED_FIFO priority, 0 = off
    bool lockMemory = false;
    // realtime.wait: "sleep" spins briefly, then sleeps on a futex (shared
    // machines); "spin" never sleeps, for stages pinned to dedicated cores,
    // where it removes the wake-up latency from every hop.
    bool busySpin = false;
    // realtime.spin_us: how long "sleep" spins before it sleeps; -1: by the
    // core (registry.hpp getSpinBudgetNs).
    double spinUs = -1;
};

PipelineConfig readPipelineConfig(const std::string& path);

}  // namespace rtmsk::pipeline
