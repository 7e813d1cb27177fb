#include "multibody/model.hpp"

#include <algorithm>
#include <functional>

#include "common/error.hpp"

namespace rtmsk {

Eigen::Matrix3d rotationBodyFixedXYZ(const Eigen::Vector3d& a) {
    return (Eigen::AngleAxisd(a.x(), Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(a.y(), Eigen::Vector3d::UnitY()) *
            Eigen::AngleAxisd(a.z(), Eigen::Vector3d::UnitZ()))
        .toRotationMatrix();
}

const char* toString(JointType type) {
    switch (type) {
        case JointType::Custom: return "CustomJoint";
        case JointType::Pin: return "PinJoint";
        case JointType::Slider: return "SliderJoint";
        case JointType::Universal: return "UniversalJoint";
        case JointType::Gimbal: return "GimbalJoint";
        case JointType::Ball: return "BallJoint";
        case JointType::Free: return "FreeJoint";
        case JointType::Planar: return "PlanarJoint";
        case JointType::Weld: return "WeldJoint";
    }
    return "?";
}

namespace {
template <class T>
int findByName(const std::vector<T>& items, const std::string& name) {
    for (std::size_t i = 0; i < items.size(); ++i)
        if (items[i].name == name) return static_cast<int>(i);
    return -1;
}
}  // namespace

int Model::findBody(const std::string& n) const { return findByName(bodies, n); }
int Model::findCoordinate(const std::string& n) const { return findByName(coordinates, n); }
int Model::findMarker(const std::string& n) const { return findByName(markers, n); }
int Model::findJoint(const std::string& n) const { return findByName(joints, n); }

Eigen::VectorXd Model::getDefaultQ() const {
    Eigen::VectorXd q(getNumCoordinates());
    for (int i = 0; i < getNumCoordinates(); ++i) q[i] = coordinates[i].defaultValue;
    return q;
}

void Model::finalize() {
    for (std::size_t b = 1; b < bodies.size(); ++b)
        if (bodies[b].joint < 0) throw makeError(sourceFile, 0, "body '" + bodies[b].name + "' is not connected by any joint");
    // Parent-before-child order, found by walking each body's chain to ground.
    jointOrder.clear();
    std::vector<int> state(bodies.size(), 0);  // 0 new, 1 visiting, 2 done
    state[0] = 2;
    std::function<void(int)> visit = [&](int body) {
        if (state[body] == 2) return;
        if (state[body] == 1) throw makeError(sourceFile, 0, "the joints form a closed loop through body '" + bodies[body].name + "'");
        state[body] = 1;
        const Joint& j = joints[bodies[body].joint];
        visit(j.parentBody);
        state[body] = 2;
        jointOrder.push_back(bodies[body].joint);
    };
    for (std::size_t b = 1; b < bodies.size(); ++b) visit(static_cast<int>(b));

    coordinatesMovingBody.assign(bodies.size(), {});
    for (int j : jointOrder) {
        const Joint& joint = joints[j];
        auto& list = coordinatesMovingBody[joint.childBody];
        list = coordinatesMovingBody[joint.parentBody];
        list.insert(list.end(), joint.coordinates.begin(), joint.coordinates.end());
    }
}

}  // namespace rtmsk
