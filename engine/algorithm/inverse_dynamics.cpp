#include "algorithm/inverse_dynamics.hpp"

#include "common/check.hpp"
#include "common/error.hpp"

namespace rtmsk {

InverseDynamicsData::InverseDynamicsData(const Model& model)
    : kin_(model), w_(model.bodies.size()), dw_(w_), v_(w_), a_(w_), appliedF_(w_), appliedM_(w_), childF_(w_), childM_(w_),
      jointLoads_(model.joints.size()), tau_(Eigen::VectorXd::Zero(model.getNumCoordinates())) {
    kin_.recordAxisRates = true;  // the forward pass reads the axes' rates rather than evaluate the joints' functions again
}

std::vector<std::string> getGeneralizedForceLabels(const Model& model) {
    std::vector<std::string> labels;
    for (const auto& c : model.coordinates) labels.push_back(c.name + (c.motionType == MotionType::Rotational ? "_moment" : "_force"));
    return labels;
}

const Eigen::VectorXd& calcInverseDynamics(const Model& m, InverseDynamicsData& data, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                                           const Eigen::VectorXd& qdd, const std::vector<AppliedLoad>& loads) {
    checkSize("calcInverseDynamics", "q", q.size(), m.getNumCoordinates());
    calcPositionKinematics(m, data.kin_, q, true);
    return calcInverseDynamicsOnPoses(m, data, q, qd, qdd, loads);
}

const Eigen::VectorXd& calcInverseDynamicsOnPoses(const Model& m, InverseDynamicsData& data, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                                                  const Eigen::VectorXd& qdd, const std::vector<AppliedLoad>& loads) {
    const auto nq = static_cast<Eigen::Index>(m.getNumCoordinates());
    checkSize("calcInverseDynamics", "q", q.size(), nq);
    checkSize("calcInverseDynamics", "qdot", qd.size(), nq);
    checkSize("calcInverseDynamics", "qddot", qdd.size(), nq);
    checkSize("calcInverseDynamics", "the workspace's bodies", data.w_.size(), m.bodies.size());
    checkSize("calcInverseDynamics", "the workspace's joints", data.jointLoads_.size(), m.joints.size());
    checkSize("calcInverseDynamics", "the workspace's coordinates", data.tau_.size(), nq);
    for (const AppliedLoad& l : loads)
        if (l.body < 0 || l.body >= static_cast<int>(m.bodies.size()) || l.forceFrame < 0 || l.forceFrame >= static_cast<int>(m.bodies.size()) ||
            l.pointFrame < 0 || l.pointFrame >= static_cast<int>(m.bodies.size()))
            throw Error("inverse dynamics of " + m.name + ": a load names body " + std::to_string(l.body) + "; the model has bodies 0-" +
                        std::to_string(m.bodies.size() - 1));
    auto& kin = data.kin_;
    auto &w = data.w_, &dw = data.dw_, &v = data.v_, &a = data.a_, &appliedF = data.appliedF_, &appliedM = data.appliedM_,
         &childF = data.childF_, &childM = data.childM_;
    auto& jointLoads = data.jointLoads_;
    Eigen::VectorXd& tau = data.tau_;
    const auto& X = kin.X_GB;
    w[0].setZero();
    dw[0].setZero();
    v[0].setZero();
    a[0].setZero();

    // Forward pass: each joint's motion relative to its frame F, from its
    // axes' rates as the position pass recorded them (their directions in
    // ground, each rotation's after the joint's earlier ones; their
    // functions' slope and curvature), so no joint function is evaluated twice.
    for (int j : m.jointOrder) {
        const Joint& joint = m.joints[j];
        const int P = joint.parentBody, B = joint.childBody;
        Eigen::Vector3d wG = Eigen::Vector3d::Zero(), dwRelG = Eigen::Vector3d::Zero();
        Eigen::Vector3d vG = Eigen::Vector3d::Zero(), aRelG = Eigen::Vector3d::Zero();
        const KinematicsData::AxisRate* rates = kin.axisRate.data() + kin.axisStart[static_cast<std::size_t>(j)];
        for (std::size_t i = 0; i < joint.axes.size(); ++i) {
            const int c = joint.axes[i].coordinate;
            if (c < 0) continue;  // a constant: no rate
            const KinematicsData::AxisRate& r = rates[i];
            const double rate = r.df * qd[c], accel = r.ddf * qd[c] * qd[c] + r.df * qdd[c];
            if (joint.axes[i].isRotation) {
                // wG so far: the angular velocity of the frames before this axis, relative to F.
                dwRelG += accel * r.direction + rate * wG.cross(r.direction);
                wG += rate * r.direction;
            } else {
                vG += rate * r.direction;
                aRelG += accel * r.direction;
            }
        }
        const Eigen::Vector3d oM = X[B] * joint.X_BM.p;  // joint centre
        const Eigen::Vector3d r = oM - X[P].p;
        const Eigen::Vector3d vM = v[P] + w[P].cross(r) + vG;
        const Eigen::Vector3d aM = a[P] + dw[P].cross(r) + w[P].cross(w[P].cross(r)) + aRelG + 2.0 * w[P].cross(vG);
        w[B] = w[P] + wG;
        dw[B] = dw[P] + dwRelG + w[P].cross(wG);
        const Eigen::Vector3d rb = X[B].p - oM;
        v[B] = vM + w[B].cross(rb);
        a[B] = aM + dw[B].cross(rb) + w[B].cross(w[B].cross(rb));
    }

    // Applied loads: gravity at each mass centre, then the external loads.
    for (std::size_t b = 0; b < m.bodies.size(); ++b) {
        const Body& body = m.bodies[b];
        appliedF[b] = body.mass * m.gravity;
        appliedM[b] = (X[b] * body.massCenter).cross(appliedF[b]);
        childF[b].setZero();
        childM[b].setZero();
    }
    for (const AppliedLoad& l : loads) {
        const Eigen::Matrix3d& R = X[l.forceFrame].R;
        const Eigen::Vector3d f = R * l.force;
        const Eigen::Vector3d p = l.hasPoint ? Eigen::Vector3d(X[l.pointFrame] * l.point) : X[l.body].p;
        appliedF[l.body] += f;
        appliedM[l.body] += p.cross(f) + R * l.torque;
    }

    // Backward pass: each joint delivers what its child needs beyond the
    // applied loads, plus what the child passes on. Moments about the ground origin.
    for (auto it = m.jointOrder.rbegin(); it != m.jointOrder.rend(); ++it) {
        const Joint& joint = m.joints[*it];
        const int B = joint.childBody;
        const Body& body = m.bodies[B];
        const Eigen::Vector3d com = X[B] * body.massCenter;
        const Eigen::Vector3d rc = com - X[B].p;
        const Eigen::Vector3d aCom = a[B] + dw[B].cross(rc) + w[B].cross(w[B].cross(rc));
        const Eigen::Matrix3d I = X[B].R * body.inertia * X[B].R.transpose();
        const Eigen::Vector3d F = body.mass * aCom;
        const Eigen::Vector3d M = I * dw[B] + w[B].cross(I * w[B]) + com.cross(F);
        const Eigen::Vector3d Fj = F - appliedF[B] + childF[B];
        const Eigen::Vector3d Mj = M - appliedM[B] + childM[B];
        childF[joint.parentBody] += Fj;
        childM[joint.parentBody] += Mj;
        JointLoad& jl = jointLoads[*it];
        jl.centerInGround = X[B] * joint.X_BM.p;
        jl.forceInGround = Fj;
        jl.momentInGround = Mj - jl.centerInGround.cross(Fj);
        jl.forceInChild = X[B].R.transpose() * Fj;
        jl.momentInChild = X[B].R.transpose() * jl.momentInGround;
        jl.forceInParent = X[joint.parentBody].R.transpose() * Fj;
        jl.momentInParent = X[joint.parentBody].R.transpose() * jl.momentInGround;
        // A coordinate's generalized force is the joint load's power along its screw.
        for (int c : joint.coordinates) tau[c] = Fj.dot(kin.linear.col(c)) + jl.momentInGround.dot(kin.axis.col(c));
    }
    return tau;
}

namespace {
Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
    Eigen::Matrix3d m;
    m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
    return m;
}
}  // namespace

void calcMassMatrix(const Model& model, const KinematicsData& kin, MassMatrixData& data, Eigen::MatrixXd& M) {
    const int nq = model.getNumCoordinates();
    checkSize("calcMassMatrix", "the kinematics' coordinates", kin.axis.cols(), nq);
    std::vector<SpatialInertia>& composite = data.composite;
    composite.resize(model.bodies.size());
    data.screws.resize(6, nq);
    M.resize(nq, nq);
    M.setZero();
    for (std::size_t b = 0; b < model.bodies.size(); ++b) {
        const Body& body = model.bodies[b];
        const Eigen::Matrix3d R = kin.X_GB[b].R;
        const Eigen::Vector3d com = kin.X_GB[b] * body.massCenter;
        const Eigen::Matrix3d c = skew(com);
        SpatialInertia& I = composite[b];
        I.topLeftCorner<3, 3>() = R * body.inertia * R.transpose() - body.mass * c * c;
        I.topRightCorner<3, 3>() = body.mass * c;
        I.bottomLeftCorner<3, 3>() = -body.mass * c;
        I.bottomRightCorner<3, 3>() = body.mass * Eigen::Matrix3d::Identity();
    }
    // Leaves first: each subtree's inertia into its parent's (all about one point, so they add).
    for (auto it = model.jointOrder.rbegin(); it != model.jointOrder.rend(); ++it) {
        const Joint& joint = model.joints[static_cast<std::size_t>(*it)];
        composite[static_cast<std::size_t>(joint.parentBody)] += composite[static_cast<std::size_t>(joint.childBody)];
    }
    for (int c = 0; c < nq; ++c) {
        data.screws.col(c).head<3>() = kin.axis.col(c);
        data.screws.col(c).tail<3>() = kin.linear.col(c) + kin.origin.col(c).cross(kin.axis.col(c));
    }
    for (int i = 0; i < nq; ++i) {
        const int body = model.joints[static_cast<std::size_t>(model.coordinates[static_cast<std::size_t>(i)].joint)].childBody;
        const Eigen::Matrix<double, 6, 1> force = composite[static_cast<std::size_t>(body)] * data.screws.col(i);
        model.forEachCoordinateMoving(body, [&](int j) { M(i, j) = M(j, i) = force.dot(data.screws.col(j)); });
    }
}

}  // namespace rtmsk
