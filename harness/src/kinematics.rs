//! Serial chains inside a [`RobotModel`]: forward kinematics and a numeric IK for any arm.

use crate::math::{DPose3, DVec3};
use crate::model::RobotModel;
use nalgebra::{DMatrix, DVector};

/// The joints between a base link and a tip link. `q` holds one value per movable joint on
/// the path, base to tip.
#[derive(Debug, Clone)]
pub struct Chain {
    pub base: usize,
    pub tip: usize,
    /// Every joint on the path, fixed ones included.
    pub path: Vec<usize>,
    /// The movable joints of `path`, in order.
    pub active: Vec<usize>,
}

impl Chain {
    pub fn new(model: &RobotModel, base: usize, tip: usize) -> Result<Self, String> {
        let path = model.path_joints(base, tip).ok_or_else(|| {
            format!("link \"{}\" is not below link \"{}\"", model.links[tip].name, model.links[base].name)
        })?;
        if let Some(&j) = path.iter().find(|&&j| model.joints[j].mimic.is_some()) {
            return Err(format!("joint \"{}\" on the chain is a mimic joint", model.joints[j].name));
        }
        let active = path.iter().copied().filter(|&j| model.joints[j].kind.is_movable()).collect();
        Ok(Self { base, tip, path, active })
    }

    pub fn dof(&self) -> usize {
        self.active.len()
    }

    /// Pose of the tip in the base frame.
    pub fn fk(&self, model: &RobotModel, q: &[f64]) -> DPose3 {
        let mut pose = DPose3::IDENTITY;
        let mut k = 0;
        for &j in &self.path {
            let joint = &model.joints[j];
            let v = if joint.kind.is_movable() {
                k += 1;
                q[k - 1]
            } else {
                0.0
            };
            pose = pose * joint.transform(v);
        }
        pose
    }

    pub fn lower(&self, model: &RobotModel) -> Vec<f64> {
        self.active.iter().map(|&j| model.joints[j].lower).collect()
    }

    pub fn upper(&self, model: &RobotModel) -> Vec<f64> {
        self.active.iter().map(|&j| model.joints[j].upper).collect()
    }

    pub fn within_limits(&self, model: &RobotModel, q: &[f64]) -> bool {
        self.active
            .iter()
            .zip(q)
            .all(|(&j, &v)| v >= model.joints[j].lower - 1e-12 && v <= model.joints[j].upper + 1e-12)
    }
}

/// Position error (m) and rotation error (rad) of `pose` against `target`.
pub fn pose_error(pose: &DPose3, target: &DPose3) -> (f64, f64) {
    let dp = (pose.translation - target.translation).length();
    (dp, crate::math::rotation_angle_between(pose.rotation, target.rotation))
}

/// 6-vector twist taking `pose` towards `target`: translation, then rotation (axis * angle),
/// both in the base frame.
fn pose_residual(pose: &DPose3, target: &DPose3) -> [f64; 6] {
    let dp = target.translation - pose.translation;
    let mut dq = target.rotation * pose.rotation.conjugate();
    if dq.w < 0.0 {
        dq = -dq;
    }
    let (axis, angle) = dq.normalize().to_axis_angle();
    let w: DVec3 = if angle.abs() < 1e-15 { DVec3::ZERO } else { axis * angle };
    [dp.x, dp.y, dp.z, w.x, w.y, w.z]
}

/// Damped least-squares IK from one seed. Returns a configuration within the joint limits
/// whose tip pose is within `tol` (m and rad) of `target`, or `None`.
pub fn numeric_ik(
    model: &RobotModel,
    chain: &Chain,
    target: &DPose3,
    seed: &[f64],
    tol: f64,
    max_iters: usize,
) -> Option<Vec<f64>> {
    let n = chain.dof();
    let lower = chain.lower(model);
    let upper = chain.upper(model);
    let mut q: Vec<f64> = seed.iter().zip(lower.iter().zip(&upper)).map(|(v, (l, u))| v.clamp(*l, *u)).collect();
    let h = 1e-7;
    let mut lambda = 1e-3;
    let mut err = residual_norm(&pose_residual(&chain.fk(model, &q), target));
    for _ in 0..max_iters {
        let pose = chain.fk(model, &q);
        let r = pose_residual(&pose, target);
        let (dp, dr) = pose_error(&pose, target);
        if dp < tol && dr < tol {
            return Some(q);
        }
        let mut jac = DMatrix::<f64>::zeros(6, n);
        for c in 0..n {
            let mut qh = q.clone();
            qh[c] += h;
            let rh = pose_residual(&chain.fk(model, &qh), target);
            for row in 0..6 {
                jac[(row, c)] = (r[row] - rh[row]) / h;
            }
        }
        let rv = DVector::from_row_slice(&r);
        let jt = jac.transpose();
        let a = &jt * &jac + DMatrix::<f64>::identity(n, n) * lambda;
        let Some(step) = a.lu().solve(&(&jt * &rv)) else { break };
        let trial: Vec<f64> = (0..n).map(|i| (q[i] + step[i]).clamp(lower[i], upper[i])).collect();
        let trial_err = residual_norm(&pose_residual(&chain.fk(model, &trial), target));
        if trial_err < err {
            q = trial;
            err = trial_err;
            lambda = (lambda * 0.3).max(1e-9);
        } else {
            lambda *= 10.0;
            if lambda > 1e6 {
                break;
            }
        }
    }
    let (dp, dr) = pose_error(&chain.fk(model, &q), target);
    (dp < tol && dr < tol).then_some(q)
}

fn residual_norm(r: &[f64; 6]) -> f64 {
    r.iter().map(|x| x * x).sum::<f64>().sqrt()
}
