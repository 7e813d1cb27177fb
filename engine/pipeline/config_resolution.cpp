#include "pipeline/config_resolution.hpp"

#include <algorithm>
#include <set>

#include "common/error.hpp"
#include "parsers/setup/external_loads_setup.hpp"
#include "pipeline/registry.hpp"

namespace rtmsk::pipeline {

std::string findDriverPlugin(const std::string& name, const std::string& pluginDir) {
    if (name.find('/') != std::string::npos) return name;
    if (pluginDir.empty()) throw Error("driver plugin '" + name + "' is a plugin's name, but no plugin folder is known here: give its path");
    if (name.size() > 3 && name.compare(name.size() - 3, 3, ".so") == 0) return pluginDir + "/" + name;
    std::string file = name;
    std::replace(file.begin(), file.end(), '-', '_');
    return pluginDir + "/rtmsk_driver_" + file + ".so";
}

namespace {

Error failAt(const PipelineConfig& c, const std::string& key, const std::string& why) { return makeError(c.file, 0, "'" + key + "': " + why); }

// The worker goes on with its frame itself (one hand-off fewer; with
// several, the one that finished the next frame), unless [cpus] pins the
// stages after it apart: "fused" then (they share a process of their own).
std::string getDefaultLayout(const PipelineConfig& c) {
    const int ik = c.cpus.get("ik", 0);
    for (const auto& chain : getNamedLayout("fused_with_ik", c))
        for (const std::string& role : chain)
            // Pinned where the one worker is not, or at all with several (the stages after IK go with the baton).
            if (const int cpu = c.cpus.get(role, 0); role != "ik" && cpu >= 0 && (c.ik.workers > 1 || cpu != ik)) return "fused";
    return "fused_with_ik";
}

void resolveCpus(const PipelineConfig& c) {
    for (const auto& [role, cpus] : c.cpus.byRole) {
        const std::string key = "cpus." + role;
        const StageSpec* stage = nullptr;
        try {
            stage = &findStage(role);
        } catch (const Error& e) {
            throw failAt(c, key, e.what());
        }
        if (cpus.size() > 1 && !stage->perWorker) throw failAt(c, key, "takes one CPU number: there is one " + role + " stage");
    }
}

void resolveLayout(PipelineConfig& c) {
    LayoutSection& layout = c.layout;
    const auto refuse = [&](const std::string& why) { return failAt(c, "layout.processes", why); };
    // The stage table's reasons (an unknown stage, a chain out of path order), under this key.
    const auto checked = [&](auto&& f) {
        try {
            return f();
        } catch (const Error& e) {
            throw refuse(e.what());
        }
    };
    if (layout.requestedName == "custom") {
        layout.name = "custom";
        layout.chains.clear();
        for (const std::string& chain : layout.requestedChains) layout.chains.push_back(checked([&] { return parseProcessName(chain, c).getRoles(); }));
    } else {
        layout.name = layout.requestedName == LayoutSection::kDefaultLayout ? getDefaultLayout(c) : layout.requestedName;
        layout.chains = checked([&] { return getNamedLayout(layout.name, c); });
    }
    std::set<std::string> placed;
    for (const auto& chain : layout.chains)
        for (const std::string& role : chain)
            if (!placed.insert(role).second) throw refuse("names stage " + role + " in two chains; a stage runs in one process");
    // A process runs on one CPU: its stages' pins must agree, and the stages a
    // baton carries between the workers' processes follow the workers' pins.
    for (const auto& chain : layout.chains) {
        int pinned = -1;
        std::string pinnedBy;
        const bool handedOver = handsOverWhatFollows(findStage(chain.front()), c);
        for (const std::string& role : chain)
            if (const int cpu = c.cpus.get(role, 0); cpu >= 0) {
                if (handedOver && role != chain.front())
                    throw failAt(c, "cpus." + role,
                                 "pins " + role + ", which runs in whichever IK worker's process holds the chain's baton (layout.processes, " +
                                     std::to_string(c.ik.workers) + " workers): pin the workers (cpus.ik) instead");
                if (pinned >= 0 && cpu != pinned)
                    throw failAt(c, "cpus." + role, "pins " + role + " to CPU " + std::to_string(cpu) + " but it shares a process with " + pinnedBy +
                                                        " (layout.processes), pinned to CPU " + std::to_string(pinned));
                pinned = cpu, pinnedBy = role;
            }
    }
}

}  // namespace

void resolvePipelineConfig(PipelineConfig& c, const std::string& pluginDir) {
    if (c.resolved) return;
    c.driver.plugin = findDriverPlugin(c.driver.plugin, pluginDir);
    // The replay's ExternalLoads already says which body each of its loads acts on.
    if (c.loads.bodies.empty() && !c.loads.autoBodies)
        if (const auto it = c.driver.options.find("external_loads"); it != c.driver.options.end())
            for (const ExternalForceSpec& f : readExternalLoads(it->second).forces) c.loads.bodies.push_back(f.appliedToBody);
    resolveCpus(c);
    resolveLayout(c);
    c.resolved = true;
}

}  // namespace rtmsk::pipeline
