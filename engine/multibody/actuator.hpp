#pragma once
// OpenSim's actuators that act on the skeleton directly, one description for
// every use (static optimisation's reserves, joint reactions' applied forces):
//   CoordinateActuator  a generalized force on one coordinate;
//   PointActuator       a force along `direction` (in ground if forceIsGlobal,
//                       else in the body) at `point` of the body (given in
//                       ground if pointIsGlobal);
//   TorqueActuator      a torque about `direction` (the axis; in ground if
//                       torqueIsGlobal, else in body A) on body A and its
//                       opposite on body B.
// Each per unit control times optimal_force. A file names coordinates and
// bodies (parsers/setup/analyze_setup.hpp readActuators); bindActuator() finds
// them in a model.
#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

#include "multibody/kinematics.hpp"
#include "multibody/loads.hpp"
#include "multibody/model.hpp"

namespace rtmsk {

struct Actuator {
    enum class Kind { Coordinate, Point, Torque };
    Kind kind = Kind::Coordinate;
    std::string name;
    std::string coordinateName;           // Coordinate
    std::string bodyName, bodyBName;      // Point: the body; Torque: bodies A and B
    int coordinate = -1, body = -1, bodyB = -1;  // in the model, once bound
    Eigen::Vector3d point = Eigen::Vector3d::Zero();
    Eigen::Vector3d direction = Eigen::Vector3d::UnitX();  // Point: the force's; Torque: the axis (unit once bound)
    bool pointIsGlobal = false, forceIsGlobal = false, torqueIsGlobal = true;
    double optimalForce = 1;
    double minControl = -std::numeric_limits<double>::infinity();
    double maxControl = std::numeric_limits<double>::infinity();
};

// Finds the actuator's coordinate or bodies in the model and normalises its
// direction; throws naming the actuator and what the model lacks.
void bindActuator(const Model& model, Actuator& actuator);

// [rt] The generalized force of one unit of the actuator's force or torque
// (N or N m; optimalForce not applied) at the pose in `kin`
// (calcPositionKinematics with derivatives), added into g (model coordinates).
void addActuatorGeneralizedForce(const Model& model, const KinematicsData& kin, const Actuator& actuator, double amount, Eigen::Ref<Eigen::VectorXd> g);

// [rt] The same force as what it applies to the skeleton: a CoordinateActuator
// a generalized force (into mobilityForces), a PointActuator a force on its
// body at its point, a TorqueActuator a torque on body A and its opposite on
// body B (appended to loads, in ground). What a joint reaction needs: the
// first passes through the joint, the others act on bodies.
void addActuatorLoads(const Model& model, const KinematicsData& kin, const Actuator& actuator, double amount, std::vector<AppliedLoad>& loads,
                      Eigen::Ref<Eigen::VectorXd> mobilityForces);

}  // namespace rtmsk
