//! Forward kinematics of the built-in UR5 against the standard DH model, and the analytic IK.

use harness::kinematics::{pose_error, Chain};
use harness::math::{DPose3, DQuat, DVec3};
use harness::robot::{scenes_dir, UR5_URDF};
use harness::ur5_ik::{ArmIk, UR5_DH};
use harness::urdf::{load_urdf, LoadOptions};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

fn ur5() -> (harness::model::RobotModel, Chain) {
    let model = load_urdf(&scenes_dir().join(UR5_URDF), &LoadOptions::default()).unwrap();
    let base = model.link_index("base_link").unwrap();
    let tool0 = model.link_index("tool0").unwrap();
    let chain = Chain::new(&model, base, tool0).unwrap();
    (model, chain)
}

/// The DH model written out independently: A_i = Rz(q) Tz(d) Tx(a) Rx(alpha), as 4x4 matrices.
fn dh_matrix_fk(q: &[f64]) -> [[f64; 4]; 4] {
    let mut t = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]];
    for i in 0..6 {
        let (st, ct) = q[i].sin_cos();
        let (sa, ca) = UR5_DH.alpha[i].sin_cos();
        let (a, d) = (UR5_DH.a[i], UR5_DH.d[i]);
        let m =
            [[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0.0, sa, ca, d], [0.0, 0.0, 0.0, 1.0]];
        let mut r = [[0.0; 4]; 4];
        for (row, r_row) in r.iter_mut().enumerate() {
            for (col, v) in r_row.iter_mut().enumerate() {
                *v = (0..4).map(|k| t[row][k] * m[k][col]).sum();
            }
        }
        t = r;
    }
    t
}

#[test]
fn fk_matches_the_dh_model() {
    let (model, chain) = ur5();
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    for _ in 0..100 {
        let q: Vec<f64> = (0..6)
            .map(|i| if i == 2 { rng.random_range(-PI..PI) } else { rng.random_range(-2.0 * PI..2.0 * PI) })
            .collect();
        let urdf = chain.fk(&model, &q);
        let dh = dh_matrix_fk(&q);
        // ur_description's base_link is the DH base frame turned by pi about z.
        let expected_p = DVec3::new(-dh[0][3], -dh[1][3], dh[2][3]);
        assert!((urdf.translation - expected_p).length() < 1e-9, "q {q:?}: {:?} vs {:?}", urdf.translation, expected_p);
        let r = harness::math::DMat3::from_quat(urdf.rotation);
        for row in 0..3 {
            for col in 0..3 {
                let sign = if row < 2 { -1.0 } else { 1.0 };
                let got = r.col(col)[row];
                assert!((got - sign * dh[row][col]).abs() < 1e-9, "rotation ({row},{col}) at {q:?}");
            }
        }
    }
}

#[test]
fn the_ur5_chain_gets_the_analytic_solver() {
    let (model, chain) = ur5();
    assert!(ArmIk::new(&model, chain).is_analytic());
}

#[test]
fn ik_round_trip_on_10000_poses() {
    let (model, chain) = ur5();
    let ik = ArmIk::new(&model, chain.clone());
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut generic = 0;
    let mut counts = [0usize; 9];
    for n in 0..10_000 {
        let q: Vec<f64> = (0..6).map(|_| rng.random_range(-PI..PI)).collect();
        let target = chain.fk(&model, &q);
        let sols = ik.solve(&model, &target, &q);
        for s in &sols {
            let (dp, dr) = pose_error(&chain.fk(&model, s), &target);
            assert!(dp < 1e-6 && dr < 1e-6, "pose {n}: solution {s:?} misses by {dp} m, {dr} rad");
            assert!(chain.within_limits(&model, s));
        }
        // The configuration the pose came from is among the solutions, and it is the closest.
        let first = &sols[0];
        assert!(first.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-6), "pose {n}: closest {first:?} is not {q:?}");
        assert!(
            sols.len() <= 8 && sols.len() % 2 == 0 || q[4].sin().abs() < 1e-3,
            "pose {n}: {} solutions",
            sols.len()
        );
        if q[4].sin().abs() > 1e-3 && q[2].sin().abs() > 1e-3 {
            generic += 1;
            counts[sols.len()] += 1;
        }
    }
    // Most poses have all 8 (shoulder, elbow and wrist each two ways); the rest 4 or 6,
    // when one shoulder side cannot reach.
    assert!(counts[8] > generic * 6 / 10, "solution counts {counts:?}");
    assert!(generic > 9900);
}

#[test]
fn unreachable_poses_have_no_solution() {
    let (model, chain) = ur5();
    let ik = ArmIk::new(&model, chain);
    let far = DPose3::from_parts(DVec3::new(1.5, 0.0, 0.3), DQuat::IDENTITY);
    assert!(ik.solve(&model, &far, &[0.0; 6]).is_empty());
}

/// Completeness: damped least squares from 96 random seeds finds no solution the analytic IK
/// lacks, and on nearly every pose it finds the same number.
#[test]
fn analytic_ik_finds_every_numeric_solution() {
    let (model, chain) = ur5();
    let ik = ArmIk::new(&model, chain.clone());
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let same_mod_2pi =
        |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| harness::math::wrap_angle(x - y).abs() < 1e-3);
    let mut equal = 0;
    let poses = 150;
    for _ in 0..poses {
        let q: Vec<f64> = (0..6).map(|_| rng.random_range(-PI..PI)).collect();
        let target = chain.fk(&model, &q);
        let analytic = ik.solve(&model, &target, &q);
        let mut numeric: Vec<Vec<f64>> = Vec::new();
        for _ in 0..96 {
            let seed: Vec<f64> = (0..6).map(|_| rng.random_range(-PI..PI)).collect();
            if let Some(s) = harness::kinematics::numeric_ik(&model, &chain, &target, &seed, 1e-9, 300) {
                if !numeric.iter().any(|n| same_mod_2pi(n, &s)) {
                    numeric.push(s);
                }
            }
        }
        for s in &numeric {
            assert!(
                analytic.iter().any(|a| same_mod_2pi(a, s)),
                "numeric solution {s:?} of {q:?} is missing from the analytic set"
            );
        }
        equal += (numeric.len() == analytic.len()) as usize;
    }
    assert!(equal * 100 >= poses * 90, "the solution counts agree on only {equal} of {poses} poses");
}

/// An arm that is not a UR5 (forearm 5 cm longer) gets the numeric solver, whose solutions
/// reproduce the pose.
#[test]
fn other_arms_fall_back_to_numeric_ik() {
    let text = std::fs::read_to_string(scenes_dir().join(UR5_URDF)).unwrap();
    let text = text.replace(
        r#"<origin xyz="0 0 0.39225" rpy="0 1.5707963267948966 0"/>"#,
        r#"<origin xyz="0 0 0.44225" rpy="0 1.5707963267948966 0"/>"#,
    );
    let model =
        harness::urdf::load_urdf_str(&text, std::path::Path::new("long_ur5.urdf"), &LoadOptions::default()).unwrap();
    let chain = Chain::new(&model, model.link_index("base_link").unwrap(), model.link_index("tool0").unwrap()).unwrap();
    let ik = ArmIk::new(&model, chain.clone());
    assert!(!ik.is_analytic());
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..20 {
        let q: Vec<f64> = (0..6).map(|_| rng.random_range(-PI..PI)).collect();
        let target = chain.fk(&model, &q);
        let near: Vec<f64> = q.iter().map(|v| v + rng.random_range(-0.3..0.3)).collect();
        let sols = ik.solve(&model, &target, &near);
        assert!(!sols.is_empty(), "no numeric solution near {q:?}");
        for s in &sols {
            let (dp, dr) = pose_error(&chain.fk(&model, s), &target);
            assert!(dp < 1e-6 && dr < 1e-6);
        }
    }
}
