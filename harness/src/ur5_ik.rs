//! Closed-form inverse kinematics of the UR5 (and any arm with the same DH structure), and the
//! arm-level IK that picks it when a chain matches and falls back to numeric IK otherwise.
//!
//! Derivation, with A_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i):
//! - the frame-5 origin p05 = p06 - d6 z6 lies at distance d4 from the plane of joints 2-4,
//!   which fixes q1 (two solutions, shoulder left/right);
//! - the z1 component of p06 is d4 + d6 cos q5, which fixes q5 (two, wrist up/down);
//! - z1 seen from frame 6 is (s5 c6, -s5 s6, c5), which fixes q6;
//! - joints 2 and 3 are then a planar two-link arm reaching the frame-4 origin (two, elbow
//!   up/down) and q4 closes the planar angle sum.

use crate::kinematics::{numeric_ik, pose_error, Chain};
use crate::math::{wrap_angle, DMat3, DPose3, DQuat, DVec3};
use crate::model::RobotModel;
use rand::{Rng, SeedableRng};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// Standard DH parameters of a 6-axis arm with a UR-style wrist.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DhParams {
    pub d: [f64; 6],
    pub a: [f64; 6],
    pub alpha: [f64; 6],
}

/// The UR5's published DH parameters.
pub const UR5_DH: DhParams = DhParams {
    d: [0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823],
    a: [0.0, -0.425, -0.39225, 0.0, 0.0, 0.0],
    alpha: [FRAC_PI_2, 0.0, 0.0, FRAC_PI_2, -FRAC_PI_2, 0.0],
};

impl DhParams {
    pub fn link(&self, i: usize, theta: f64) -> DPose3 {
        let (s, c) = theta.sin_cos();
        DPose3::from_parts(
            DVec3::new(self.a[i] * c, self.a[i] * s, self.d[i]),
            DQuat::from_rotation_z(theta) * DQuat::from_rotation_x(self.alpha[i]),
        )
    }

    pub fn fk(&self, q: &[f64]) -> DPose3 {
        (0..6).fold(DPose3::IDENTITY, |t, i| t * self.link(i, q[i]))
    }

    /// Every solution of the DH model for `t06`, angles in (-pi, pi]; up to 8. At a wrist
    /// singularity (q5 = 0 or pi) q6 is free and is returned as 0.
    pub fn ik(&self, t06: &DPose3) -> Vec<[f64; 6]> {
        let [d1, _, _, d4, _, d6] = self.d;
        let _ = d1;
        let (a2, a3) = (self.a[1], self.a[2]);
        let r = DMat3::from_quat(t06.rotation);
        let (x6, y6, z6) = (r.x_axis, r.y_axis, r.z_axis);
        let p = t06.translation;
        let p05 = p - z6 * d6;
        let rxy = p05.x.hypot(p05.y);
        let mut out = Vec::with_capacity(8);
        if rxy < d4.abs() || rxy < 1e-12 {
            return out;
        }
        let psi = p05.y.atan2(p05.x);
        let phi = (d4 / rxy).clamp(-1.0, 1.0).acos();
        for q1 in [psi + phi + FRAC_PI_2, psi - phi + FRAC_PI_2] {
            let (s1, c1) = q1.sin_cos();
            let c5 = (p.x * s1 - p.y * c1 - d4) / d6;
            if c5.abs() > 1.0 + 1e-9 {
                continue;
            }
            let c5 = c5.clamp(-1.0, 1.0);
            for q5 in [c5.acos(), -c5.acos()] {
                let s5 = q5.sin();
                let q6 = if s5.abs() < 1e-12 {
                    0.0
                } else {
                    ((-y6.x * s1 + y6.y * c1) / s5).atan2((x6.x * s1 - x6.y * c1) / s5)
                };
                let t14 = self.link(0, q1).inverse() * *t06 * (self.link(4, q5) * self.link(5, q6)).inverse();
                let (x, y) = (t14.translation.x, t14.translation.y);
                let c3 = (x * x + y * y - a2 * a2 - a3 * a3) / (2.0 * a2 * a3);
                if c3.abs() > 1.0 + 1e-9 {
                    continue;
                }
                let c3 = c3.clamp(-1.0, 1.0);
                for q3 in [c3.acos(), -c3.acos()] {
                    let s3 = q3.sin();
                    let q2 = y.atan2(x) - (a3 * s3).atan2(a2 + a3 * c3);
                    let col0 = t14.rotation * DVec3::X;
                    let q4 = col0.y.atan2(col0.x) - q2 - q3;
                    out.push([q1, q2, q3, q4, q5, q6].map(wrap_angle));
                }
            }
        }
        out
    }
}

/// A chain whose forward kinematics equals `left * dh.fk(q) * right`.
#[derive(Debug, Clone)]
pub struct AnalyticArm {
    pub dh: DhParams,
    pub left: DPose3,
    pub right: DPose3,
}

impl AnalyticArm {
    /// Recognises a chain that is the DH arm up to fixed base and tool transforms: the base
    /// offset is tried as identity and as the half turn about z that ur_description uses, the
    /// tool offset is read off at q = 0, and the match is confirmed at random configurations.
    pub fn detect(model: &RobotModel, chain: &Chain, dh: DhParams) -> Option<Self> {
        if chain.dof() != 6 || chain.active.iter().any(|&j| model.joints[j].kind == crate::model::JointKind::Prismatic)
        {
            return None;
        }
        let zero = [0.0; 6];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for left in [DPose3::from_rotation(DQuat::from_rotation_z(PI)), DPose3::IDENTITY] {
            let right = dh.fk(&zero).inverse() * left.inverse() * chain.fk(model, &zero);
            let arm = AnalyticArm { dh, left, right };
            let matches = (0..20).all(|_| {
                let q: Vec<f64> = (0..6).map(|_| rng.random_range(-PI..PI)).collect();
                let (dp, dr) = pose_error(&arm.fk(&q), &chain.fk(model, &q));
                dp < 1e-9 && dr < 1e-9
            });
            if matches {
                return Some(arm);
            }
        }
        None
    }

    pub fn fk(&self, q: &[f64]) -> DPose3 {
        self.left * self.dh.fk(q) * self.right
    }

    /// Solutions for a tip pose in the chain's base frame, angles in (-pi, pi].
    pub fn ik(&self, target: &DPose3) -> Vec<[f64; 6]> {
        self.dh.ik(&(self.left.inverse() * *target * self.right.inverse()))
    }
}

/// How an arm's inverse kinematics is computed.
#[derive(Debug, Clone)]
pub enum IkMethod {
    Analytic(AnalyticArm),
    /// Damped least squares from the reference and from seeded random restarts.
    Numeric {
        restarts: usize,
    },
}

/// Inverse kinematics of one chain: every distinct solution inside the joint limits.
#[derive(Debug, Clone)]
pub struct ArmIk {
    pub chain: Chain,
    pub method: IkMethod,
}

/// Solutions reproduce the target to this (m, rad); anything worse is numerical garbage.
const IK_ACCEPT: f64 = 1e-7;

impl ArmIk {
    pub fn new(model: &RobotModel, chain: Chain) -> Self {
        let method = match AnalyticArm::detect(model, &chain, UR5_DH) {
            Some(arm) => IkMethod::Analytic(arm),
            None => IkMethod::Numeric { restarts: 16 },
        };
        Self { chain, method }
    }

    pub fn is_analytic(&self) -> bool {
        matches!(self.method, IkMethod::Analytic(_))
    }

    /// Every solution within the joint limits, each joint taken at the 2*pi-equivalent value
    /// closest to `reference`; sorted by distance to `reference`, closest first.
    pub fn solve(&self, model: &RobotModel, target: &DPose3, reference: &[f64]) -> Vec<Vec<f64>> {
        let lower = self.chain.lower(model);
        let upper = self.chain.upper(model);
        let mut sols: Vec<Vec<f64>> = Vec::new();
        let push = |q: Vec<f64>, sols: &mut Vec<Vec<f64>>| {
            let (dp, dr) = pose_error(&self.chain.fk(model, &q), target);
            if dp > IK_ACCEPT || dr > IK_ACCEPT {
                return;
            }
            if sols.iter().any(|s| s.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-6)) {
                return;
            }
            sols.push(q);
        };
        match &self.method {
            IkMethod::Analytic(arm) => {
                for raw in arm.ik(target) {
                    let mut q = Vec::with_capacity(6);
                    for i in 0..6 {
                        match nearest_equivalent(raw[i], reference.get(i).copied().unwrap_or(0.0), lower[i], upper[i]) {
                            Some(v) => q.push(v),
                            None => break,
                        }
                    }
                    if q.len() == 6 {
                        push(q, &mut sols);
                    }
                }
            }
            IkMethod::Numeric { restarts } => {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x1c);
                let n = self.chain.dof();
                for attempt in 0..=*restarts {
                    let seed: Vec<f64> = if attempt == 0 {
                        reference.to_vec()
                    } else {
                        (0..n).map(|i| sample_in(&mut rng, lower[i], upper[i])).collect()
                    };
                    if let Some(q) = numeric_ik(model, &self.chain, target, &seed, IK_ACCEPT * 0.1, 200) {
                        push(q, &mut sols);
                    }
                }
            }
        }
        let dist = |q: &Vec<f64>| q.iter().zip(reference).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
        sols.sort_by(|a, b| dist(a).total_cmp(&dist(b)));
        sols
    }

    /// The solution closest to `reference`.
    pub fn closest(&self, model: &RobotModel, target: &DPose3, reference: &[f64]) -> Option<Vec<f64>> {
        self.solve(model, target, reference).into_iter().next()
    }
}

fn sample_in(rng: &mut impl Rng, lo: f64, hi: f64) -> f64 {
    let lo = if lo.is_finite() { lo } else { -PI };
    let hi = if hi.is_finite() { hi } else { PI };
    rng.random_range(lo..=hi)
}

/// The value `angle + 2*pi*k` inside [lo, hi] closest to `reference`.
fn nearest_equivalent(angle: f64, reference: f64, lo: f64, hi: f64) -> Option<f64> {
    let k = ((reference - angle) / TAU).round();
    let mut best: Option<f64> = None;
    for dk in [-1.0, 0.0, 1.0, -2.0, 2.0] {
        let v = angle + (k + dk) * TAU;
        if v >= lo - 1e-12 && v <= hi + 1e-12 {
            let v = v.clamp(lo, hi);
            if best.is_none_or(|b| (v - reference).abs() < (b - reference).abs()) {
                best = Some(v);
            }
        }
    }
    best
}
