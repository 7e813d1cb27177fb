#include "multibody/actuator.hpp"

#include "common/error.hpp"

namespace rtmsk {

void bindActuator(const Model& model, Actuator& a) {
    const auto body = [&](const std::string& name) {
        const int b = model.findBody(name);
        if (b < 0) throw Error("actuator '" + a.name + "' names body '" + name + "', which " + model.sourceFile + " does not have");
        return b;
    };
    switch (a.kind) {
        case Actuator::Kind::Coordinate:
            a.coordinate = model.findCoordinate(a.coordinateName);
            if (a.coordinate < 0)
                throw Error("coordinate actuator '" + a.name + "' names coordinate '" + a.coordinateName + "', which " + model.sourceFile +
                            " does not have");
            break;
        case Actuator::Kind::Point:
            a.body = body(a.bodyName);
            a.direction.normalize();
            break;
        case Actuator::Kind::Torque:
            a.body = body(a.bodyName);
            a.bodyB = body(a.bodyBName);
            a.direction.normalize();
            break;
    }
}

void addActuatorGeneralizedForce(const Model& model, const KinematicsData& kin, const Actuator& a, double amount, Eigen::Ref<Eigen::VectorXd> g) {
    const auto& X = kin.X_GB;
    switch (a.kind) {
        case Actuator::Kind::Coordinate: g[a.coordinate] += amount; break;
        case Actuator::Kind::Point: {
            const Transform& body = X[static_cast<std::size_t>(a.body)];
            const Eigen::Vector3d x = a.pointIsGlobal ? a.point : body * a.point;
            const Eigen::Vector3d d = amount * (a.forceIsGlobal ? a.direction : body.R * a.direction);
            model.forEachCoordinateMoving(a.body, [&](int c) { g[c] += d.dot(calcStationRate(kin, c, x)); });
            break;
        }
        case Actuator::Kind::Torque: {
            const Eigen::Vector3d t = amount * (a.torqueIsGlobal ? a.direction : X[static_cast<std::size_t>(a.body)].R * a.direction);
            model.forEachCoordinateMoving(a.body, [&](int c) { g[c] += t.dot(kin.axis.col(c)); });
            model.forEachCoordinateMoving(a.bodyB, [&](int c) { g[c] -= t.dot(kin.axis.col(c)); });
            break;
        }
    }
}

void addActuatorLoads(const Model& model, const KinematicsData& kin, const Actuator& a, double amount, std::vector<AppliedLoad>& loads,
                      Eigen::Ref<Eigen::VectorXd> mobilityForces) {
    const auto& X = kin.X_GB;
    AppliedLoad l;  // in ground: forceFrame and pointFrame 0
    switch (a.kind) {
        case Actuator::Kind::Coordinate: mobilityForces[a.coordinate] += amount; return;
        case Actuator::Kind::Point: {
            const Transform& body = X[static_cast<std::size_t>(a.body)];
            l.body = a.body;
            l.hasPoint = true;
            l.point = a.pointIsGlobal ? a.point : body * a.point;
            l.force = amount * (a.forceIsGlobal ? a.direction : body.R * a.direction);
            loads.push_back(l);
            return;
        }
        case Actuator::Kind::Torque: {
            l.torque = amount * (a.torqueIsGlobal ? a.direction : X[static_cast<std::size_t>(a.body)].R * a.direction);
            l.body = a.body;
            loads.push_back(l);
            l.body = a.bodyB;
            l.torque = -l.torque;
            loads.push_back(l);
            return;
        }
    }
}

}  // namespace rtmsk
