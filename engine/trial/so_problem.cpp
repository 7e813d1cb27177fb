#include "trial/so_problem.hpp"

#include "common/error.hpp"
#include "parsers/setup/so_setup.hpp"

namespace rtmsk {

std::vector<Actuator> bindActuators(const Model& model, std::vector<Actuator> actuators) {
    for (Actuator& a : actuators) bindActuator(model, a);
    return actuators;
}

StaticOptimizationProblem makeStaticOptimizationProblem(const Model& model, const std::vector<std::string>& actuatorFiles,
                                                        const StaticOptimizationSettings& settings, std::vector<std::string>* warnings) {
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
    if (model.muscles.empty() && specs.empty()) throw Error(model.sourceFile + " has no muscles and no actuators are given");
    return StaticOptimizationProblem(model, bindActuators(model, std::move(specs)), settings);
}

}  // namespace rtmsk
