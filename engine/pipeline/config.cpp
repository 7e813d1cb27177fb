#include "config.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <set>
#include <toml++/toml.h>

#include "common/error.hpp"
#include "parsers/setup/external_loads_setup.hpp"
#include "pipeline/registry.hpp"

namespace rtmsk::pipeline {

namespace fs = std::filesystem;

namespace {
// What a TOML value is, for messages: "the string \"x\"", "the number 1.7".
std::string describe(const toml::node& n) {
    if (const auto* v = n.as_string()) return "the string \"" + **v + "\"";
    if (const auto* v = n.as_floating_point()) return "the number " + std::to_string(**v);
    if (const auto* v = n.as_integer()) return "the integer " + std::to_string(**v);
    if (n.is_boolean()) return "a true/false value";
    if (n.is_array()) return "a list";
    if (n.is_table()) return "a table";
    return "a date or time";
}
// Every digit a double has (std::to_string keeps six decimals: 1e-7 -> "0.000000").
std::string formatNumber(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}
}  // namespace

PipelineConfig readPipelineConfig(const std::string& path) {
    toml::table t;
    try {
        t = toml::parse_file(path);
    } catch (const toml::parse_error& e) {
        throw makeError(path, static_cast<int>(e.source().begin.line), std::string("invalid TOML: ") + std::string(e.description()));
    }
    PipelineConfig c;
    c.file = path;
    const fs::path base = fs::absolute(path).parent_path();
    // Every key this function reads is noted, so any other key (a typo) can be refused.
    std::set<std::string> consulted;
    auto at = [&](const std::string& key) {
        consulted.insert(key);
        return t.at_path(key);
    };
    auto fail = [&](const std::string& key, const std::string& why) -> Error { return makeError(path, 0, "'" + key + "': " + why); };
    auto resolve = [&](const std::string& p) { return fs::path(p).is_absolute() ? p : (base / p).lexically_normal().string(); };
    auto str = [&](const char* key, std::string& out, bool required, bool isPath) {
        const auto node = at(key);
        if (!node) {
            if (required) throw fail(key, "is required");
            return;
        }
        if (!node.is_string()) throw fail(key, "must be a string");
        out = isPath ? resolve(**node.as_string()) : **node.as_string();
    };
    auto num = [&](const char* key, double& out, double lo, double hi) {
        const auto node = at(key);
        if (!node) return;
        if (!node.is_number()) throw fail(key, "must be a number, not " + describe(*node.node()));
        out = node.value<double>().value();
        if (!(out >= lo && out <= hi)) throw fail(key, "must be between " + std::to_string(lo) + " and " + std::to_string(hi));
    };
    // Whole numbers must be TOML integers: 1.7 workers is a mistake, not 1.
    auto integer = [&](const char* key, std::int64_t& out, std::int64_t lo, std::int64_t hi) {
        const auto node = at(key);
        if (!node) return;
        if (!node.is_integer()) throw fail(key, "must be a whole number (an integer), not " + describe(*node.node()));
        out = node.value<std::int64_t>().value();
        if (out < lo || out > hi) throw fail(key, std::to_string(out) + " is out of range: must be from " + std::to_string(lo) + " to " + std::to_string(hi));
    };
    const int cores = static_cast<int>(sysconf(_SC_NPROCESSORS_ONLN));
    auto cpu = [&](const std::string& key, const toml::node& node) {
        if (!node.is_integer()) throw fail(key, "must be a CPU number, not " + describe(node));
        const std::int64_t v = node.value<std::int64_t>().value();  // range-checked before any narrowing
        if (v < 0 || v >= cores) throw fail(key, "CPU " + std::to_string(v) + " does not exist (this machine has CPUs 0-" + std::to_string(cores - 1) + ")");
        return static_cast<int>(v);
    };
    str("instance", c.instance, false, false);
    str("model.file", c.modelFile, true, true);
    str("ik.tasks", c.ikTasksFile, false, true);
    num("ik.accuracy", c.ikAccuracy, 1e-12, 1.0);
    num("ik.constraint_weight", c.ikConstraintWeight, 0, std::numeric_limits<double>::infinity());  // TOML spells infinity `inf`
    std::int64_t workers = c.ikWorkers;
    integer("ik.workers", workers, 1, kMaxIkWorkers);
    c.ikWorkers = static_cast<int>(workers);
    num("ik.outlier_distance_m", c.ikOutlierDistance, 0.001, std::numeric_limits<double>::infinity());
    num("ik.outlier_median_factor", c.ikOutlierMedianFactor, 0, 1e6);
    num("ik.deadline_ms", c.ikDeadlineMs, 1, 60000);
    std::int64_t minMarkers = c.ikMinMarkers;
    integer("ik.min_markers", minMarkers, 0, kMaxMarkers);
    c.ikMinMarkers = static_cast<int>(minMarkers);
    num("filter.cutoff_hz", c.cutoffHz, 0.01, 1e4);
    // A bare name ("qualisys", "rtmsk_driver_qualisys.so") is a plugin of this install: the CLI finds it.
    str("driver.plugin", c.driverPlugin, true, false);
    if (c.driverPlugin.find('/') != std::string::npos) c.driverPlugin = resolve(c.driverPlugin);
    if (const auto node = at("driver.options"); node && !node.is_table()) throw fail("driver.options", "must be a table of options, not " + describe(*node.node()));
    if (const auto* opts = at("driver.options").as_table())
        for (const auto& [k, v] : *opts) {
            if (v.is_string()) c.driverOptions[std::string(k.str())] = **v.as_string();
            else if (v.is_integer()) c.driverOptions[std::string(k.str())] = std::to_string(v.value<std::int64_t>().value());
            else if (v.is_boolean()) c.driverOptions[std::string(k.str())] = v.value<bool>().value() ? "1" : "0";
            else if (v.is_number()) c.driverOptions[std::string(k.str())] = formatNumber(v.value<double>().value());
            else throw fail("driver.options." + std::string(k.str()), "must be a string, a number or true/false");
        }
    for (const char* pathKey : {"trc", "external_loads", "model", "file"})
        if (auto it = c.driverOptions.find(pathKey); it != c.driverOptions.end()) it->second = resolve(it->second);
    const auto bodiesNode = at("loads.bodies");
    if (bodiesNode && bodiesNode.is_string() && **bodiesNode.as_string() == "auto") {
        c.autoPlateBodies = true;
    } else if (bodiesNode && !bodiesNode.is_array()) {
        throw fail("loads.bodies", "must be \"auto\" or a list of body names such as [\"calcn_r\", \"calcn_l\"], not " + describe(*bodiesNode.node()));
    } else if (const auto* bodies = bodiesNode.as_array()) {
        for (const auto& b : *bodies) {
            if (!b.is_string()) throw fail("loads.bodies", "must be a list of body names");
            c.plateBodies.push_back(**b.as_string());
        }
    } else if (const auto it = c.driverOptions.find("external_loads"); it != c.driverOptions.end()) {
        // The replay's ExternalLoads already says which body each of its loads acts on.
        for (const ExternalForceSpec& f : readExternalLoads(it->second).forces) c.plateBodies.push_back(f.appliedToBody);
    }
    num("loads.min_load_n", c.minPlateLoadN, 0, 1e5);
    if (const auto node = at("muscles.enabled"); node) {
        if (!node.is_boolean()) throw fail("muscles.enabled", "must be true or false");
        c.musclesEnabled = node.value<bool>().value();
    }
    str("muscles.reserves", c.reservesFile, false, true);
    num("muscles.activation_exponent", c.activationExponent, 1.000001, 100);
    if (const auto node = at("muscles.use_muscle_physiology"); node) {
        if (!node.is_boolean()) throw fail("muscles.use_muscle_physiology", "must be true or false");
        c.useMusclePhysiology = node.value<bool>().value();
    }
    if (const auto node = at("imu.sensor_to_opensim"); node) {
        const auto* angles = node.as_array();
        if (!angles || angles->size() != 3) throw fail("imu.sensor_to_opensim", "must be three angles in radians, e.g. [-1.5707963267948966, 0, 0]");
        for (std::size_t k = 0; k < 3; ++k) {
            const auto v = (*angles)[k].value<double>();
            if (!v || !std::isfinite(*v) || std::abs(*v) > 7) throw fail("imu.sensor_to_opensim", "must be three angles in radians");
            c.imuSensorToOpenSim[k] = *v;
        }
    }
    std::int64_t calibrateFrames = c.imuCalibrateFrames;
    integer("imu.calibrate_frames", calibrateFrames, 0, 100000);
    c.imuCalibrateFrames = static_cast<int>(calibrateFrames);
    str("imu.base_imu", c.imuBase, false, false);
    str("imu.heading_axis", c.imuHeadingAxis, false, false);
    if (c.imuBase.empty() != c.imuHeadingAxis.empty()) throw fail(c.imuBase.empty() ? "imu.heading_axis" : "imu.base_imu", "needs imu.base_imu and imu.heading_axis together");
    if (!c.imuHeadingAxis.empty()) {
        std::string axis = c.imuHeadingAxis;
        if (axis.front() == '-' || axis.front() == '+') axis.erase(0, 1);
        if (axis != "x" && axis != "y" && axis != "z") throw fail("imu.heading_axis", "must be x, y or z, optionally signed");
    }
    str("output.directory", c.outputDirectory, false, true);
    str("output.joint_loads", c.jointLoadsNormalize, false, false);
    num("output.height_m", c.heightM, 0.3, 3.0);
    if (c.jointLoadsNormalize != "none" && c.jointLoadsNormalize != "mass" && c.jointLoadsNormalize != "mass-height")
        throw fail("output.joint_loads", "must be \"none\", \"mass\" or \"mass-height\", not \"" + c.jointLoadsNormalize + "\"");
    if (c.jointLoadsNormalize == "mass-height" && c.heightM == 0) throw fail("output.joint_loads", "\"mass-height\" needs output.height_m");
    std::int64_t cap = c.channelCapacity;
    integer("channels.capacity", cap, 16, 1 << 20);
    c.channelCapacity = static_cast<std::uint32_t>(cap);
    if (c.channelCapacity & (c.channelCapacity - 1)) throw fail("channels.capacity", "must be a power of two");
    num("sequencer.wait_ms", c.sequencerWaitMs, 1, 60000);
    for (const StageSpec& stage : getStageRegistry()) {
        const std::string key = std::string("cpus.") + stage.role;
        const auto node = at(key);
        if (!node) continue;
        std::vector<int>& list = c.cpus[stage.role];
        if (!node.is_array() && !node.is_integer()) throw fail(key, "must be a CPU number or a list of them, not " + describe(*node.node()));
        if (const auto* many = node.as_array()) {
            if (!stage.perWorker) throw fail(key, "takes one CPU number: there is one " + std::string(stage.role) + " stage");
            for (std::size_t i = 0; i < many->size(); ++i) list.push_back(cpu(key + "[" + std::to_string(i) + "]", *many->get(i)));
        } else {
            list.push_back(cpu(key, *node.node()));
        }
    }
    c.layoutName = PipelineConfig::getDefaultLayout(c);
    c.chains = getNamedLayout(c.layoutName, c);
    if (const auto node = at("layout.processes")) {
        const auto refuse = [&](const std::string& why) { return fail("layout.processes", why); };
        // The registry's reasons (an unknown stage, a chain out of path order), under this key.
        const auto parse = [&](auto&& f) {
            try {
                return f();
            } catch (const Error& e) {
                throw refuse(e.what());
            }
        };
        if (const auto name = node.value<std::string>()) {
            c.layoutName = *name;
            c.chains = parse([&] { return getNamedLayout(*name, c); });
        } else if (const auto* list = node.as_array()) {
            c.layoutName = "custom";
            c.chains.clear();
            for (const auto& entry : *list) {
                if (!entry.is_string()) throw refuse("each chain is a string of stages joined by '+', such as \"sequencer+filter+dynamics\"");
                c.chains.push_back(parse([&] { return parseProcessName(**entry.as_string(), c).getRoles(); }));
            }
        } else {
            throw refuse("must be a layout's name or a list of chains, not " + describe(*node.node()));
        }
        std::set<std::string> placed;
        for (const auto& chain : c.chains)
            for (const std::string& role : chain)
                if (!placed.insert(role).second) throw refuse("names stage " + role + " in two chains; a stage runs in one process");
    }
    for (const auto& chain : c.chains) {
        int pinned = -1;
        std::string pinnedBy;
        const bool handedOver = handsOverWhatFollows(findStage(chain.front()), c);
        for (const std::string& role : chain)
            if (const int cpu = c.getCpu(role, 0); cpu >= 0) {
                if (handedOver && role != chain.front())
                    throw fail("cpus." + role,
                               "pins " + role +
                                   ", which runs in whichever IK worker's process holds the chain's baton (layout.processes, " +
                                   std::to_string(c.ikWorkers) + " workers): pin the workers (cpus.ik) instead");
                if (pinned >= 0 && cpu != pinned)
                    throw fail("cpus." + role, "pins " + role + " to CPU " + std::to_string(cpu) + " but it shares a process with " + pinnedBy +
                                                   " (layout.processes), pinned to CPU " + std::to_string(pinned));
                pinned = cpu, pinnedBy = role;
            }
    }
    std::int64_t prio = 0;
    integer("realtime.fifo_priority", prio, 0, 99);
    c.fifoPriority = static_cast<int>(prio);
    if (const auto node = at("realtime.lock_memory")) {
        if (!node.is_boolean()) throw fail("realtime.lock_memory", "must be true or false");
        c.lockMemory = node.value<bool>().value();
    }
    if (const auto node = at("realtime.wait")) {
        const auto mode = node.value<std::string>();
        if (!mode || (*mode != "sleep" && *mode != "spin")) throw fail("realtime.wait", "must be \"sleep\" or \"spin\"");
        c.busySpin = *mode == "spin";
    }
    num("realtime.spin_us", c.spinUs, 0, 10000);
    for (const auto& [section, node] : t) {
        const std::string name(section.str());
        const auto refuseUnread = [&](const std::string& key) {
            if (!consulted.count(key)) throw fail(key, "is not a known setting (see the README's configuration section)");
        };
        if (const auto* sub = node.as_table(); sub && !consulted.count(name)) {
            for (const auto& [k, v] : *sub) refuseUnread(name + "." + std::string(k.str()));
        } else {
            refuseUnread(name);
        }
    }
    return c;
}

const char* PipelineConfig::getDefaultLayout(const PipelineConfig& c) {
    const int ik = c.getCpu("ik", 0);
    for (const auto& chain : getNamedLayout("fused_with_ik", c))
        for (const std::string& role : chain)
            // Pinned where the one worker is not, or at all with several (the stages after IK go with the baton).
            if (const int cpu = c.getCpu(role, 0); role != "ik" && cpu >= 0 && (c.ikWorkers > 1 || cpu != ik)) return "fused";
    return "fused_with_ik";
}

int PipelineConfig::getCpu(const std::string& role, int index) const {
    const auto it = cpus.find(role);
    if (it == cpus.end() || it->second.empty()) return -1;
    return it->second[static_cast<std::size_t>(std::max(index, 0)) % it->second.size()];
}

}  // namespace rtmsk::pipeline
