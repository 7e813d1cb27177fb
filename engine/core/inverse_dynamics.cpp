#include "inverse_dynamics.hpp"

#include "error.hpp"

namespace rtmsk {

InverseDynamicsSolver::InverseDynamicsSolver(const Model& model)
    : model_(model), kin_(model), w_(model.bodies.size()), dw_(w_), v_(w_), a_(w_), appliedF_(w_), appliedM_(w_), childF_(w_),
      childM_(w_), jointLoads_(model.joints.size()) {}

std::vector<std::string> InverseDynamicsSolver::getLabels() const {
    std::vector<std::string> labels;
    for (const auto& c : model_.coordinates) labels.push_back(c.name + (c.motionType == MotionType::Rotational ? "_moment" : "_force"));
    return labels;
}

void InverseDynamicsSolver::calcGeneralizedForces(const Eigen::VectorXd& q, const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd,
                                                  const std::vector<AppliedLoad>& loads, Eigen::VectorXd& tau) {
    const Model& m = model_;
    calcPositionKinematics(m, kin_, q, true);
    const auto& X = kin_.X_GB;
    w_[0].setZero();
    dw_[0].setZero();
    v_[0].setZero();
    a_[0].setZero();

    // Forward pass: each joint's motion relative to its frame F, from its axes.
    for (int j : m.jointOrder) {
        const Joint& joint = m.joints[j];
        const int P = joint.parentBody, B = joint.childBody;
        Eigen::Vector3d wRel = Eigen::Vector3d::Zero(), dwRel = Eigen::Vector3d::Zero();
        Eigen::Vector3d vRel = Eigen::Vector3d::Zero(), aRel = Eigen::Vector3d::Zero();
        Eigen::Vector3d wBefore = Eigen::Vector3d::Zero();  // angular velocity of the frames before this axis, in F
        Eigen::Matrix3d Rbefore = Eigen::Matrix3d::Identity();
        for (const TransformAxis& ax : joint.axes) {
            const int c = ax.coordinate;
            const FunctionValue fv = ax.function.calc(c >= 0 ? q[c] : 0.0);
            const double rate = c >= 0 ? fv.df * qd[c] : 0.0;
            const double accel = c >= 0 ? fv.ddf * qd[c] * qd[c] + fv.df * qdd[c] : 0.0;
            if (ax.isRotation) {
                const Eigen::Vector3d u = Rbefore * ax.axis;  // this rotation's axis, in F
                wRel += rate * u;
                dwRel += accel * u + rate * wBefore.cross(u);
                wBefore += rate * u;
                if (fv.f != 0.0) Rbefore = Rbefore * Eigen::AngleAxisd(fv.f, ax.axis).toRotationMatrix();
            } else {
                vRel += rate * ax.axis;
                aRel += accel * ax.axis;
            }
        }
        const Eigen::Matrix3d R_GF = X[P].R * joint.X_PF.R;
        const Eigen::Vector3d oM = X[B] * joint.X_BM.p;  // joint centre
        const Eigen::Vector3d r = oM - X[P].p;
        const Eigen::Vector3d wG = R_GF * wRel, vG = R_GF * vRel;
        const Eigen::Vector3d vM = v_[P] + w_[P].cross(r) + vG;
        const Eigen::Vector3d aM = a_[P] + dw_[P].cross(r) + w_[P].cross(w_[P].cross(r)) + R_GF * aRel + 2.0 * w_[P].cross(vG);
        w_[B] = w_[P] + wG;
        dw_[B] = dw_[P] + R_GF * dwRel + w_[P].cross(wG);
        const Eigen::Vector3d rb = X[B].p - oM;
        v_[B] = vM + w_[B].cross(rb);
        a_[B] = aM + dw_[B].cross(rb) + w_[B].cross(w_[B].cross(rb));
    }

    // Applied loads: gravity at each mass centre, then the external loads.
    for (std::size_t b = 0; b < m.bodies.size(); ++b) {
        const Body& body = m.bodies[b];
        appliedF_[b] = body.mass * m.gravity;
        appliedM_[b] = (X[b] * body.massCenter).cross(appliedF_[b]);
        childF_[b].setZero();
        childM_[b].setZero();
    }
    for (const AppliedLoad& l : loads) {
        const Eigen::Matrix3d& R = X[l.forceFrame].R;
        const Eigen::Vector3d f = R * l.force;
        const Eigen::Vector3d p = l.hasPoint ? Eigen::Vector3d(X[l.pointFrame] * l.point) : X[l.body].p;
        appliedF_[l.body] += f;
        appliedM_[l.body] += p.cross(f) + R * l.torque;
    }

    // Backward pass: each joint delivers what its child needs beyond the
    // applied loads, plus what the child passes on. Moments about the ground origin.
    tau.resize(m.getNumCoordinates());
    for (auto it = m.jointOrder.rbegin(); it != m.jointOrder.rend(); ++it) {
        const Joint& joint = m.joints[*it];
        const int B = joint.childBody;
        const Body& body = m.bodies[B];
        const Eigen::Vector3d com = X[B] * body.massCenter;
        const Eigen::Vector3d rc = com - X[B].p;
        const Eigen::Vector3d aCom = a_[B] + dw_[B].cross(rc) + w_[B].cross(w_[B].cross(rc));
        const Eigen::Matrix3d I = X[B].R * body.inertia * X[B].R.transpose();
        const Eigen::Vector3d F = body.mass * aCom;
        const Eigen::Vector3d M = I * dw_[B] + w_[B].cross(I * w_[B]) + com.cross(F);
        const Eigen::Vector3d Fj = F - appliedF_[B] + childF_[B];
        const Eigen::Vector3d Mj = M - appliedM_[B] + childM_[B];
        childF_[joint.parentBody] += Fj;
        childM_[joint.parentBody] += Mj;
        JointLoad& jl = jointLoads_[*it];
        jl.centerInGround = X[B] * joint.X_BM.p;
        jl.forceInGround = Fj;
        jl.momentInGround = Mj - jl.centerInGround.cross(Fj);
        jl.forceInChild = X[B].R.transpose() * Fj;
        jl.momentInChild = X[B].R.transpose() * jl.momentInGround;
        // A coordinate's generalized force is the joint load's power along its screw.
        for (int c : joint.coordinates) tau[c] = Fj.dot(kin_.linear.col(c)) + jl.momentInGround.dot(kin_.axis.col(c));
    }
}

}  // namespace rtmsk
