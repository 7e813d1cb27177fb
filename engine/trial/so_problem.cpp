#include "trial/so_problem.hpp"

#include "common/error.hpp"
#include "parsers/setup/analyze_setup.hpp"

namespace rtmsk {

std::vector<Actuator> bindActuators(const Model& model, std::vector<Actuator> actuators) {
    for (Actuator& a : actuators) bindActuator(model, a);
    return actuators;
}

std::vector<Actuator> collectActuators(const Model& model, const std::vector<std::string>& actuatorFiles, std::vector<std::string>* warnings) {
    std::vector<Actuator> specs = readActuators(model.sourceFile);
    const auto isTaken = [&](const std::string& name) {
        for (const auto& m : model.muscles)
            if (m.name == name) return true;
        for (const auto& s : specs)
            if (s.name == name) return true;
        return false;
    };
    for (const auto& f : actuatorFiles)
        for (const auto& spec : readActuators(f)) {
            if (!isTaken(spec.name)) specs.push_back(spec);
            else if (warnings) warnings->push_back(f + ": actuator '" + spec.name + "' is already in the model; the model's is kept (as OpenSim does)");
        }
    return bindActuators(model, std::move(specs));
}

StaticOptimizationProblem makeStaticOptimizationProblem(const Model& model, const std::vector<std::string>& actuatorFiles,
                                                        const StaticOptimizationSettings& settings, std::vector<std::string>* warnings) {
    std::vector<Actuator> actuators = collectActuators(model, actuatorFiles, warnings);
    if (model.muscles.empty() && actuators.empty()) throw Error(model.sourceFile + " has no muscles and no actuators are given");
    return StaticOptimizationProblem(model, std::move(actuators), settings);
}

}  // namespace rtmsk
