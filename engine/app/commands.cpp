#include "commands.hpp"

#include <algorithm>
#include <cstring>
#include <sstream>

#include "common/error.hpp"
#include "rtmsk_version.hpp"

namespace rtmsk::cli {

#ifndef RTMSK_WITH_VIEW
// A build without the view (RTMSK_BUILD_VIEW=OFF, as the sanitizer build): the command is listed and says so.
int runView(const Flags&) { throw Error("this rtmsk was built without the view (RTMSK_BUILD_VIEW=OFF)"); }
#endif

namespace {

int runHelpCommand(const Flags& flags);
int runVersionCommand(const Flags&);
int runManCommand(const Flags&);

const OptionSpec kQuiet{"quiet", nullptr, "no progress bar or loader warnings"};
const OptionSpec kTimeRange{"time-range", "t0,t1", "the frames to solve (s)"};
// A C3D as `rtmsk convert`, `ik`, `id` and `analyze delay` read it.
const OptionSpec kC3d{"c3d", "<trial.c3d>", "a C3D's markers (and plates) instead of OpenSim's files"};
const OptionSpec kAxes{"axes", "x,z,-y", "the C3D lab's axes as the model's: a Z-up lab into OpenSim's Y-up is x,z,-y (default: as recorded)"};
const OptionSpec kBodies{"bodies", "calcn_r,calcn_l", "the body each plate's load acts on, in plate order (- leaves a plate out); default: the "
                                                       "foot whose markers are nearest the plate's centre of pressure"};
const OptionSpec kMinLoad{"min-load", "<N>", "below this normal force a plate's point is its centre, not its centre of pressure (default 0: "
                                             "OpenSim's C3D reader's values)"};

std::vector<CommandSpec> makeCommands() {
    return {
        {"demo", "the whole pipeline on the embedded model, no files needed",
         {"demo [--seconds 5] [--workers 2] [--noise-mm 1.0] [--out-dir rtmsk-demo] [--instance rtmsk]"},
         "Runs the real-time pipeline on the embedded model with the synthetic driver (a known gait at 100 Hz, in real time), "
         "then reports how well it recovered the known joint angles.",
         {{"seconds", "<s>", "length of the synthetic trial"},
          {"workers", "<n>", "IK worker processes"},
          {"noise-mm", "<mm>", "Gaussian marker noise (standard deviation)"},
          {"out-dir", "<dir>", "where the configuration and the recorded tables go"},
          {"instance", "<name>", "shared-memory instance name (two demos side by side need two names)"}},
         &runDemo},
        {"ik", "inverse kinematics: an OpenSim IK setup, or a model and markers",
         {"ik --setup <ik_setup.xml> [options]", "ik --model <m.osim> --trc <markers.trc> --out <result.mot> [options]"},
         "Runs OpenSim's InverseKinematicsTool (marker IK) or OpenSense's IMUInverseKinematicsTool (orientation IK) from its "
         "setup, unmodified; the options override the setup. Writes the motion, and as asked <name>_ik_marker_errors.sto "
         "(OpenSim's columns, then converged, markers_used, markers_rejected, valid) and <name>_ik_model_marker_locations.sto. "
         "A frame that does not converge is listed and the exit status is 3.",
         {{"setup", "<xml>", "an OpenSim InverseKinematicsTool or IMUInverseKinematicsTool setup"},
          {"model", "<m.osim>", "the model, instead of the setup's"},
          {"trc", "<markers.trc>", "the markers, instead of the setup's"},
          kC3d,
          kAxes,
          {"tasks", "<xml>", "an IKTaskSet (default: every marker in both model and markers, weight 1)"},
          {"out", "<result.mot>", "the output motion"},
          {"results-dir", "<dir>", "where the reports go (default: the setup's results_directory, else the motion's folder)"},
          {"accuracy", "<1e-5>", "solver accuracy"},
          {"constraint-weight", "<inf>", "couplers: inf = exact, a number = penalty weight"},
          kTimeRange,
          {"min-markers", "<n>", "a frame with fewer markers is flagged invalid (default: half the marker tasks, at least 3)"},
          {"fill-gaps", nullptr, "fill marker gaps from each body's markers first, as the live pipeline's [gaps] does (doc/gaps.md)"},
          {"max-gap", "<s>", "with --fill-gaps, the longest gap filled (default 0.5)"},
          {"orientations", "<quaternions.sto>", "IMU IK: the orientations, instead of the setup's"},
          {"report-errors", nullptr, "write <name>_ik_marker_errors.sto"},
          {"report-marker-locations", nullptr, "write <name>_ik_model_marker_locations.sto"},
          kQuiet},
         &runIk},
        {"id", "inverse dynamics: an OpenSim ID setup, or a model and coordinates",
         {"id --setup <id_setup.xml> [options]", "id --model <m.osim> --coordinates <ik.mot> --out <id.sto> [options]"},
         "Reproduces OpenSim's InverseDynamicsTool step by step (padding, Butterworth low-pass, splines) and writes OpenSim's "
         "columns in its order, and beside them <out stem>_joint_loads.sto: each joint's load on its child in the child's and "
         "the parent's frame, and its centre (<joint>_on_<child>_in_<frame>_fx ... _mz).",
         {{"setup", "<xml>", "an OpenSim InverseDynamicsTool setup; the options override it"},
          {"model", "<m.osim>", "the model"},
          {"coordinates", "<ik.mot>", "the coordinates (an IK result)"},
          {"external-loads", "<xml>", "an OpenSim ExternalLoads file"},
          kC3d,
          kAxes,
          kBodies,
          kMinLoad,
          {"cutoff", "<Hz>", "low-pass cut-off for the coordinates (negative: none)"},
          kTimeRange,
          {"out", "<id.sto>", "the output"},
          {"normalize", "none|mass|mass-height", "the joint loads per kg of body mass (moments also per metre of --height)"},
          {"height", "<m>", "the subject's height, for --normalize mass-height"},
          kQuiet},
         &runId},
        {"so", "static optimisation from an OpenSim AnalyzeTool setup",
         {"so --setup <analyze_setup.xml> [--model m.osim] [--coordinates ik.mot] [--external-loads grf.xml] [--results-dir DIR] [--quiet]"},
         "Runs an AnalyzeTool setup's StaticOptimization as OpenSim runs it: the coordinates low-passed and splined as the "
         "AnalyzeTool does, the model's muscles (force-length-velocity at full activation with a rigid tendon when "
         "use_muscle_physiology is true) and the force_set_files' actuators, the activation exponent as set. Writes "
         "<name>_StaticOptimization_activation.sto and _force.sto into the results directory; a frame that does not converge "
         "is listed (exit status 3). The setup's other analyses are named, and run by rtmsk analyze.",
         {{"setup", "<xml>", "the AnalyzeTool setup"},
          {"model", "<m.osim>", "the model, instead of the setup's"},
          {"coordinates", "<ik.mot>", "the coordinates, instead of the setup's"},
          {"external-loads", "<xml>", "the ExternalLoads, instead of the setup's"},
          {"results-dir", "<dir>", "where the results go, instead of the setup's"},
          kQuiet},
         &runSo},
        {"scale", "an OpenSim ScaleTool setup: scaling and marker placement",
         {"scale --setup <scale_setup.xml> [--out-dir DIR] [--model generic.osim] [--static static.trc] [--quiet]"},
         "Runs OpenSim's ScaleTool from its setup: the generic model with the setup's marker set, scaled by its measurements "
         "and manual scales (in scaling_order), masses to the subject's, then the markers placed on the static pose "
         "(MarkerPlacer). Writes the setup's outputs: scaled model, applied scale set, placed model, static-pose motion, marker set.",
         {{"setup", "<xml>", "the ScaleTool setup"},
          {"out-dir", "<dir>", "where the outputs go (default: the setup's paths, relative to its folder)"},
          {"model", "<generic.osim>", "the generic model, instead of the setup's model_file"},
          {"static", "<static.trc>", "the static trial, instead of the setup's marker_file"},
          {"quiet", nullptr, "no per-measurement lines"}},
         &runScale},
        {"imu", "OpenSense's IMU placer: a calibrated model",
         {"imu place --setup <imuPlacer.xml> [--model m.osim] [--orientations calib.sto] [--output calibrated.osim] [--quiet]"},
         "OpenSense's IMUPlacer: each orientation column <body>_imu is placed on that body (at its mass centre) so that the "
         "model's default pose reads the first row's orientation, after sensor_to_opensim_rotations and the heading correction "
         "(base_imu_label, base_heading_axis). Writes the calibrated model (OpenSim 4 format, IMU frames and IMU components "
         "added) that rtmsk and OpenSim both load.",
         {{"setup", "<xml>", "the IMUPlacer setup"},
          {"model", "<m.osim>", "the model, instead of the setup's"},
          {"orientations", "<calib.sto>", "the calibration orientations, instead of the setup's"},
          {"output", "<calibrated.osim>", "the calibrated model (default: the setup's output_model_file, else calibrated_<model>)"},
          kQuiet},
         &runImu,
         1,
         1},
        {"convert", "a C3D as OpenSim's files: TRC, ground-reaction .mot, ExternalLoads",
         {"convert <trial.c3d> [--out-dir DIR] [--axes x,z,-y] [--model m.osim | --bodies calcn_r,calcn_l] [--min-load 0] [--quiet]"},
         "Writes DIR/<trial>.trc (markers, m), DIR/<trial>_grf.mot (each plate's load on the subject at every analog sample: "
         "<n>_ground_force_v*, _force_p*, _torque_*) and, with --model or --bodies, DIR/<trial>_external_loads.xml (which body "
         "each plate's load acts on).",
         {{"out-dir", "<dir>", "where the files go (default: beside the C3D)"},
          kAxes,
          {"model", "<m.osim>", "assign each plate to the foot (calcn_* body) whose markers are nearest its centre of pressure during "
                                "contact, printed with the distances"},
          kBodies,
          kMinLoad,
          kQuiet},
         &runConvert,
         1,
         1},
        {"fill", "marker gaps filled: a TRC or C3D's markers as a filled TRC",
         {"fill <markers.trc> [--model m.osim] [--method cluster|lowrank|spline] [--max-gap 0.5] [--out filled.trc] [--quiet]",
          "fill --c3d <trial.c3d> [--axes x,z,-y] --model m.osim [options]"},
         "Fills each marker's gaps and writes the markers as a TRC (metres; a gap it cannot fill stays blank), with a line per "
         "marker saying what was missing and what was filled. cluster (the default; needs --model): from the markers on the "
         "same body, as the live pipeline's [gaps] fills them (frame by frame, a reference shape learnt from frames where the "
         "body's markers were all seen, two seen markers and a neighbour's joint centre when fewer are); lowrank: a low-rank "
         "(PCA) reconstruction over the whole trial; spline: a natural cubic spline through the marker's samples. doc/gaps.md "
         "compares them against markers that were really there.",
         {{"model", "<m.osim>", "the model whose bodies the markers are on (cluster)"},
          kC3d,
          kAxes,
          {"method", "<name>", "cluster, lowrank or spline (default cluster)"},
          {"max-gap", "<s>", "the longest gap filled (default 0.5)"},
          {"out", "<filled.trc>", "the output (default: <trial>_filled.trc beside the input)"},
          kQuiet},
         &runFill,
         0,
         1},
        {"events", "gait events (heel strike, toe off) from kinematics, checked against plates",
         {"events --model <m.osim> --coordinates <ik.mot> [--method zeni|velocity|gyro] [--causal] [--out events.txt]",
          "events --model <m.osim> (--trc <markers.trc> | --c3d <trial.c3d> [--axes x,z,-y]) [--tasks <ik_tasks.xml>] [options]",
          "events ... (--compare <external_loads.xml> | --c3d <trial.c3d> [--axes x,z,-y]) [--threshold 20]"},
         "Finds each foot's heel strikes and toe offs in an IK result (from markers or IMUs) by the model's own feet: zeni "
         "(Zeni et al. 2008: the heel's most forward and the toe's most backward position relative to the pelvis; the default), "
         "velocity (O'Connor et al. 2007: the foot centre's vertical velocity) or gyro (Aminian et al. 2002: the shank's "
         "sagittal angular velocity, as a shank gyroscope measures it). A trial's markers (--trc, or a C3D without "
         "--coordinates) are solved by IK first, as rtmsk ik would. --causal runs the live detector frame by frame and "
         "states each event's latency. With plates, compares with their threshold crossings. Writes a table: time, foot, "
         "event, source, latency (doc/kinetics.md).",
         {{"model", "<m.osim>", "the model the coordinates belong to (feet: calcn_r and calcn_l)"},
          {"coordinates", "<ik.mot>", "an IK result"},
          {"trc", "<markers.trc>", "a trial's markers instead: solved by IK first"},
          {"tasks", "<xml>", "with markers: the IKTaskSet (default: every marker in both model and trial, weight 1)"},
          {"method", "<name>", "zeni, velocity or gyro (default zeni)"},
          {"causal", nullptr, "the live (causal) detector, frame by frame, with each event's latency (zeni)"},
          {"cutoff", "<Hz>", "low-pass of the coordinates before the detector (default 6; -1: none)"},
          kTimeRange,
          {"compare", "<external_loads.xml>", "measured plates (an OpenSim ExternalLoads file) to compare with"},
          kC3d,
          kAxes,
          {"threshold", "<N>", "the plates' contact threshold (default 20)"},
          {"out", "<events.txt>", "write the table here (default: print it)"},
          kQuiet},
         &runEvents,
         0,
         0},
        {"grf", "ground reactions predicted from kinematics alone, checked against plates",
         {"grf --model <m.osim> --coordinates <ik.mot> --out <predicted_grf.mot> [--mass kg] [--method zeni]",
          "grf --model <m.osim> (--trc <markers.trc> | --c3d <trial.c3d> [--axes x,z,-y]) [--tasks <ik_tasks.xml>] [options]",
          "grf ... (--compare <external_loads.xml> | --c3d <trial.c3d> [--axes x,z,-y])"},
         "Predicts each foot's ground reaction (force, centre of pressure, free moment) from an IK result: the total from the "
         "model's own dynamics (the root's load in inverse dynamics without external loads: the exact Newton-Euler sum), split "
         "between the feet through double support by a smooth transition (Ren et al. 2008) at events found as rtmsk events "
         "finds them. Writes OpenSim's GRF .mot, <out>_external_loads.xml (applying it to calcn_r and calcn_l: rtmsk id and "
         "OpenSim accept it) and <out>_events.txt. With plates, prints the comparison of doc/kinetics.md: per foot and "
         "component r and RMSE, the total against the plates' sum, centre of pressure, events, and the joint moments of ID "
         "with predicted against measured loads. A trial's markers (--trc, or a C3D without --coordinates) are solved by IK "
         "first.",
         {{"model", "<m.osim>", "the model the coordinates belong to (a free root, feet calcn_r and calcn_l)"},
          {"coordinates", "<ik.mot>", "an IK result"},
          {"trc", "<markers.trc>", "a trial's markers instead: solved by IK first"},
          {"tasks", "<xml>", "with markers: the IKTaskSet (default: every marker in both model and trial, weight 1)"},
          {"out", "<predicted_grf.mot>", "the GRF file; its ExternalLoads and events beside it"},
          {"cutoff", "<Hz>", "low-pass of the coordinates before differentiation, as rtmsk id (default 6)"},
          kTimeRange,
          {"mass", "<kg>", "the subject's mass: the model's masses and inertias scaled to it (default: the model's)"},
          {"method", "<name>", "the events that split the load: zeni, velocity or gyro (default zeni)"},
          {"floor-height", "<m>|auto", "the floor's height along the vertical (default 0, where OpenSim's labs put it; auto: the lowest heel or toe point of the trial)"},
          {"root-from-feet", nullptr, "rebuild the root's translation from the stance feet first (IMU IK holds the pelvis still); writes <out>_motion.mot, the motion the loads fit"},
          {"treadmill", nullptr, "with --root-from-feet: the belt's speed taken out of the rebuilt root, so it stays over the treadmill's plates"},
          {"compare", "<external_loads.xml>", "measured plates (an OpenSim ExternalLoads file) to compare with"},
          kC3d,
          kAxes,
          {"threshold", "<N>", "the plates' contact threshold (default 20)"},
          kQuiet},
         &runGrf,
         0,
         0},
        {"analyze", "analyses: the real-time cut-off (delay), and OpenSim AnalyzeTool setups",
         {"analyze --setup <analyze_setup.xml> [--model <m.osim>] [--forces <force.sto>] [--knee-contact knee_r,knee_l] [--results-dir <dir>]",
          "analyze delay (--setup <ik_setup.xml> --external-loads <grf.xml> | --c3d <trial.c3d> --model <m.osim> [--axes x,z,-y]) [options]"},
         "analyze --setup: an OpenSim AnalyzeTool setup, unmodified: each analysis of its AnalysisSet that is on, in order. "
         "JointReaction (the loads each joint transmits, with every actuator of forces_file applied by name and the accelerations "
         "of forward dynamics, as OpenSim's; <name>_JointReaction_ReactionLoads.sto; with --knee-contact, the knees' medial and "
         "lateral contact forces, <name>_JointReaction_KneeContact.sto) and StaticOptimization (as rtmsk so) run; "
         "any other is named and skipped.\n"
         "analyze delay: which real-time filter cut-off to choose. IK once, then for each cut-off the pipeline's causal filter "
         "and ID against OpenSim's offline ID chain (zero-phase at --reference-cutoff): the delay by cross-correlation, and the "
         "joint-moment RMSE and time-aligned RMSE over gait cycles (from contact to contact of a ground load); the two minima "
         "bound the choice. Writes DIR/delay_analysis.csv, delay_analysis_per_dof.csv, .svg and .txt (default DIR: <trial>_delay).",
         {{"setup", "<xml>", "an OpenSim AnalyzeTool setup; with delay, an IK setup (model, markers, tasks)"},
          {"model", "<m.osim>", "the model, instead of the setup's"},
          {"forces", "<force.sto>", "JointReaction's forces_file, instead of the setup's"},
          {"knee-contact", "<joint,...>", "JointReaction: split these knees' contact force medial and lateral (Winby et al. 2009)"},
          {"intercondylar-distance", "<m>", "the distance between the condyles' contact points (default 0.04)"},
          {"coordinates", "<ik.mot>", "the AnalyzeTool's coordinates, instead of its coordinates or states file"},
          {"states", "<states.sto>", "the AnalyzeTool's states (q and <coordinate>_u), instead of its coordinates or states file"},
          {"results-dir", "<dir>", "where an AnalyzeTool setup's results go, instead of its results_directory"},
          {"trc", "<markers.trc>", "the markers, instead of the setup's"},
          {"tasks", "<xml>", "an IKTaskSet"},
          {"external-loads", "<xml>", "the ground loads (an OpenSim ExternalLoads file)"},
          kC3d,
          kAxes,
          kBodies,
          kMinLoad,
          {"out-dir", "<dir>", "where the results go"},
          {"from", "<Hz>", "the lowest cut-off tried (default 1)"},
          {"to", "<Hz>", "the highest (default 80; cut-offs above a quarter of the frame rate are skipped, and said so)"},
          {"step", "<Hz>", "the step between cut-offs (default 1)"},
          {"reference-cutoff", "<Hz>", "the offline chain's cut-off (default 6)"},
          kQuiet},
         &runAnalyze,
         0,
         1},
        {"doctor", "is this PC ready for real-time work",
         {"doctor [pipeline.toml]"},
         "Checks isolated cores (isolcpus, nohz_full, rcu_nocbs), the CPU governor and boost, RLIMIT_RTPRIO, RLIMIT_MEMLOCK and "
         "capabilities, transparent huge pages, swap, the clocksource and irqbalance; with a pipeline file also its [cpus] "
         "(shared or non-isolated cores, SMT siblings, spinning stages sharing a core) and realtime settings. Each finding comes "
         "with a remedy; the exit status is 1 on a blocking problem.",
         {},
         &runDoctor,
         0,
         1},
        {"run", "the real-time pipeline on your model and driver",
         {"run <pipeline.toml> [--seconds S] [--overwrite] [--check]"},
         "Acquisition, IK workers, sequencer, filter, inverse dynamics, [muscles] and recorder as isolated, pinned processes "
         "over shared memory; Ctrl-C stops it cleanly. The file's keys: doc/config.md. An output folder that already holds a "
         "recording is refused, so a session is never overwritten by accident.",
         {{"seconds", "<s>", "stop after this long, as Ctrl-C would (a looped replay, a live device); default: when the driver ends"},
          {"overwrite", nullptr, "replace the recording already in the output folder"},
          {"check", nullptr, "check the file (every key, the model, the driver's markers and plates against the model), run nothing"}},
         &runPipelineCommand,
         1,
         1},
        {"latency", "the latency benchmark of this machine",
         {"latency <pipeline.toml> [--rate 200,1000,2000] [--seconds 10] [--compare other.toml] [--readers N] [--reader-cpus 0,1] [--report DIR] "
          "[--keep-recordings] [--overwrite]"},
         "Runs the pipeline file (its pinning, real-time settings and driver) at each rate, interleaved with --compare's file, "
         "with N feedback readers, and prints every span's p50/p99/p99.9/max, dropped and lost frames, and the floor (the "
         "layout's hand-offs between processes x the one-way wake of a sleeping process measured here at that rate, + the IK "
         "solve, static optimisation's and the joint reactions' own work) with end-to-end's ratio to it, the readers' end to end "
         "against the floor with their hand-off, then a verdict and what to try next; writes DIR/latency.csv and an "
         "end_to_end.svg histogram per run. Each run lasts --seconds whatever the driver; its recording is removed after it "
         "is read, unless --keep-recordings.",
         {{"rate", "<Hz,...>", "the rates (the synthetic driver only)"},
          {"seconds", "<s>", "the length of each run (default 10)"},
          {"compare", "<other.toml>", "a second pipeline file, run interleaved"},
          {"readers", "<n>", "feedback readers attached to each run"},
          {"reader-cpus", "<cpu,...>", "the readers' CPUs, in turn"},
          {"report", "<dir>", "where the report goes (default rtmsk-latency)"},
          {"keep-recordings", nullptr, "keep each run's recording (its tables) in the report"},
          {"overwrite", nullptr, "replace an earlier report in the same folder"}},
         &runLatency,
         1,
         1},
        {"probe", "is my camera streaming? a driver plugin's rate, markers and plates",
         {"probe --plugin <driver> [--option key=value]... [--frames N] [--seconds S] [--trc out.trc] [--grf out.mot] [--quiet]"},
         "Connects a driver plugin and prints the rate and its jitter, the markers present and missing, plate loads and lost "
         "device frames; records what arrived as a TRC and a GRF .mot.",
         {{"plugin", "<driver>", "qualisys, natnet, ximu3, ngimu, c3d-replay, file-replay, orientation-replay, synthetic, or a .so path"},
          {"option", "key=value", "a driver option (repeat it), e.g. --option host=10.0.0.2", true},
          {"frames", "<n>", "stop after N frames"},
          {"seconds", "<s>", "stop after S seconds (default 10 when neither is given)"},
          {"trc", "<out.trc>", "write the markers (m, model axes)"},
          {"grf", "<out.mot>", "write the plate loads: <plate>_ground_force_v*, _force_p*, _torque_* per plate"},
          kQuiet},
         &runProbe},
        {"simulate", "a recorded trial served as a vendor's real-time server",
         {"simulate qtm|natnet --c3d <trial.c3d> [--host 127.0.0.1] [--port P] [--rate Hz] [--no-loop] [--seconds S] [--multicast 239.255.42.99] [--version 3.0]",
          "simulate ximu3|ngimu --orientations <quaternion .sto> [--host 127.0.0.1] [--port 9000] [--speed 1] [--ascii] [--no-loop] [--seconds S]"},
         "Serves a recorded trial as the vendor's real-time server would stream it live, for tests, demos and labs without the "
         "devices. qtm: Qualisys Track Manager's RT protocol on TCP (default port 22223), UDP streaming on request. natnet: "
         "OptiTrack Motive, commands on UDP (default port 1510), frames to port 1511 (unicast to each connected client, or to "
         "--multicast). ximu3: one x-io x-IMU3 per column of an OpenSense orientation file, each sending its Quaternion and "
         "Inertial messages over UDP to --host, port --port + column, stamped by a clock of its own. ngimu: the same as x-io "
         "NGIMUs (OSC bundles of /sensors and /quaternion, time-tagged by each device).",
         {{"c3d", "<trial.c3d>", "qtm, natnet: the trial"},
          {"orientations", "<quaternions.sto>", "ximu3, ngimu: the orientations"},
          {"host", "<address>", "where to serve (default loopback only)"},
          {"port", "<port>", "the port (the first, for IMUs)"},
          {"rate", "<Hz>", "frames per second (default: the trial's)"},
          {"seconds", "<s>", "stop serving after this long"},
          {"multicast", "<group>", "natnet: stream to this group"},
          {"version", "<3.0>", "natnet: the NatNet version to speak (3.0, 3.1, 4.0, 4.1)"},
          {"speed", "<x>", "ximu3, ngimu: times the file's own rate"},
          {"no-loop", nullptr, "end after the last frame (QTM sends NoMoreData)"},
          {"ascii", nullptr, "ximu3: ASCII messages instead of binary"}},
         &runSimulate,
         1,
         1},
        {"top", "live view of a running pipeline: stage rates, ring fill, drops, latency",
         {"top [instance] [--once] [--wait S]"},
         "Reads a running pipeline's statistics twice a second: the one named, or the one running, or, with several, the "
         "default instance rtmsk (every reader's default).",
         {{"once", nullptr, "print one sample and exit"},
          {"wait", "<s>", "wait this long for the pipeline to start (one just started in the background)"}},
         &runTop,
         0,
         1},
        {"view", "live web page of a running pipeline",
         {"view [instance] [--port 8080] [--address 127.0.0.1]"},
         "Serves a page with the angle and moment plots and a stick figure of a running pipeline.",
         {{"port", "<port>", "TCP port (default 8080)"}, {"address", "<address>", "address to listen on (default loopback only)"}},
         &runView,
         0,
         1},
        {"help", "this list, or one command's options", {"help [command]"}, "", {}, &runHelpCommand, 0, 1},
        {"version", "the version and the git commit it was built from", {"version", "--version"}, "", {}, &runVersionCommand},
        {"__stage", "a stage process (started by rtmsk run)", {"__stage <process> <instance> <index> <supervisor pid>"}, "", {}, &runStageCommand, 3, 4,
         true},
        {"__man", "the man page rtmsk(1), in roff", {"__man"}, "", {}, &runManCommand, 0, 0, true},
    };
}

int runHelpCommand(const Flags& flags) {
    if (flags.operands.empty()) {
        std::fputs(formatUsage().c_str(), stdout);
        return 0;
    }
    const CommandSpec* c = findCommand(flags.operands[0]);
    if (!c) throw Error("no command '" + flags.operands[0] + "' (rtmsk help lists them)");
    std::fputs(formatHelp(*c).c_str(), stdout);
    return 0;
}

int runVersionCommand(const Flags&) {
    std::printf("%s\n", getVersionLine().c_str());
    return 0;
}

int runManCommand(const Flags&) {
    std::fputs(formatManPage().c_str(), stdout);
    return 0;
}

// Wraps text at `width` columns, each line starting with `indent`.
std::string wrap(const std::string& text, std::size_t indent, std::size_t width = 100) {
    std::string out, line(indent, ' ');
    std::istringstream words(text);
    for (std::string w; words >> w;) {
        if (line.size() > indent && line.size() + 1 + w.size() > width) {
            out += line + "\n";
            line.assign(indent, ' ');
        }
        line += (line.size() > indent ? " " : "") + w;
    }
    if (line.size() > indent) out += line + "\n";
    return out;
}

std::string formatOption(const OptionSpec& o) { return std::string("--") + o.name + (o.value ? std::string(" ") + o.value : std::string()); }

// roff needs its backslashes and leading dots escaped.
std::string roff(const std::string& text) {
    std::string out;
    for (char c : text) out += c == '\\' ? std::string("\\\\") : c == '-' ? std::string("\\-") : std::string(1, c);
    return out;
}

}  // namespace

const std::vector<CommandSpec>& getCommands() {
    static const std::vector<CommandSpec> commands = makeCommands();
    return commands;
}

const CommandSpec* findCommand(const std::string& name) {
    for (const CommandSpec& c : getCommands())
        if (name == c.name) return &c;
    return nullptr;
}

Flags parseFlags(const CommandSpec& command, int argc, char** argv) {
    Flags f;
    for (int i = 0; i < argc; ++i) {
        const std::string a = argv[i];
        if (a.rfind("--", 0) != 0 || a.size() == 2) {
            f.operands.push_back(a);
            continue;
        }
        const auto spec = std::find_if(command.options.begin(), command.options.end(), [&](const OptionSpec& o) { return a == std::string("--") + o.name; });
        if (spec == command.options.end())
            throw Error("unknown option '" + a + "' for rtmsk " + command.name + " (rtmsk " + command.name + " --help lists its options)");
        auto& values = f.values[spec->name];
        if (!values.empty() && !spec->repeatable) throw Error("option " + a + " is given twice");
        if (!spec->value) {
            values.push_back("1");
            continue;
        }
        if (i + 1 >= argc) throw Error("option " + a + " needs a value: " + formatOption(*spec));
        values.push_back(argv[++i]);
    }
    const auto operands = static_cast<int>(f.operands.size());
    if (operands < command.minOperands || operands > command.maxOperands) {
        std::string usage;
        for (const char* s : command.synopsis) usage += std::string("\n  rtmsk ") + s;
        throw Error(std::string(operands < command.minOperands ? "too few" : "unexpected") + " arguments" +
                    (operands > command.maxOperands ? " ('" + f.operands.back() + "')" : std::string()) + "; usage:" + usage);
    }
    return f;
}

std::string formatUsage() {
    std::string out = getVersionLine() + ", real-time musculoskeletal engine\n\nusage: rtmsk <command> [options]\n\n";
    for (const CommandSpec& c : getCommands()) {
        if (c.hidden) continue;
        char line[160];
        std::snprintf(line, sizeof line, "  %-9s %s\n", c.name, c.summary);
        out += line;
    }
    return out + "\nrtmsk <command> --help (or rtmsk help <command>) lists a command's options; man rtmsk has them all.\n";
}

std::string formatHelp(const CommandSpec& c) {
    std::string out;
    for (const char* s : c.synopsis) out += std::string("rtmsk ") + s + "\n";
    if (*c.description) out += "\n" + wrap(c.description, 2);
    if (!c.options.empty()) out += "\noptions:\n";
    for (const OptionSpec& o : c.options) {
        char line[96];
        std::snprintf(line, sizeof line, "  %-30s", formatOption(o).c_str());
        std::string text = line;
        if (text.size() > 32) text += "\n" + std::string(32, ' ');
        const std::string help = wrap(o.help, 32);
        out += text + help.substr(std::min<std::size_t>(32, help.size()));
    }
    return out;
}

std::string formatManPage() {
    std::string out = ".TH RTMSK 1 \"\" \"" + roff(getVersionLine()) + "\" \"User Commands\"\n.SH NAME\nrtmsk \\- real-time musculoskeletal engine\n";
    out += ".SH SYNOPSIS\n.B rtmsk\n.I command\n[\n.I options\n]\n.SH DESCRIPTION\n";
    out += "rtmsk computes joint angles (inverse kinematics), joint moments (inverse dynamics), muscle forces (static "
           "optimisation) and joint loads from markers, IMUs and force plates on OpenSim models, offline from OpenSim's "
           "files and live as a pipeline of pinned processes over shared memory. It reads OpenSim's .osim, .trc, .mot, "
           ".sto, .c3d and setup files itself.\n";
    out += ".SH COMMANDS\n";
    for (const CommandSpec& c : getCommands()) {
        if (c.hidden) continue;
        out += ".SS " + std::string(c.name) + "\n";
        for (const char* s : c.synopsis) out += ".B rtmsk " + roff(s) + "\n.br\n";
        out += roff(c.summary) + ".\n";
        if (*c.description) out += ".PP\n" + roff(c.description) + "\n";
        for (const OptionSpec& o : c.options) out += ".TP\n.B " + roff(formatOption(o)) + "\n" + roff(o.help) + "\n";
    }
    out += ".SH FILES\n.TP\n.I /usr/share/doc/rtmsk/\nthe README and the documentation (one page per tool, the pipeline file's keys, "
           "deployment)\n.TP\n.I /usr/share/rtmsk/examples/lab.toml.example\na pipeline file for a dedicated lab PC\n";
    out += ".SH SEE ALSO\nThe project's README.md and doc/.\n";
    return out;
}

std::string getVersionLine() { return std::string("rtmsk ") + kRtmskVersion + " (git " + kRtmskGitCommit + ")"; }

}  // namespace rtmsk::cli
