//! Time parameterization of joint-space paths within per-joint velocity limits.
//!
//! The path is followed at one shared speed: the path parameter s is measured in seconds at
//! full speed (each segment takes max_j |dq_j| / vmax_j), and s(t) follows a trapezoidal
//! profile with unit top speed and acceleration `accel`, so no joint exceeds its limit and the
//! arm starts and ends at rest.

#[derive(Debug, Clone)]
pub struct Trajectory {
    waypoints: Vec<Vec<f64>>,
    /// s at each waypoint.
    s_at: Vec<f64>,
    length: f64,
    accel: f64,
    t_accel: f64,
    peak: f64,
    duration: f64,
}

impl Trajectory {
    pub fn new(waypoints: Vec<Vec<f64>>, vmax: &[f64], accel: f64) -> Self {
        assert!(!waypoints.is_empty(), "a trajectory needs at least one waypoint");
        let mut s_at = vec![0.0];
        for w in waypoints.windows(2) {
            let seg = w[0].iter().zip(&w[1]).zip(vmax).map(|((a, b), v)| (b - a).abs() / v).fold(0.0, f64::max);
            s_at.push(s_at.last().unwrap() + seg);
        }
        let length = *s_at.last().unwrap();
        let (t_accel, peak, duration) = if length <= 0.0 {
            (0.0, 0.0, 0.0)
        } else if length >= 1.0 / accel {
            (1.0 / accel, 1.0, length + 1.0 / accel)
        } else {
            let ta = (length / accel).sqrt();
            (ta, accel * ta, 2.0 * ta)
        };
        Self { waypoints, s_at, length, accel, t_accel, peak, duration }
    }

    pub fn duration(&self) -> f64 {
        self.duration
    }

    pub fn waypoints(&self) -> &[Vec<f64>] {
        &self.waypoints
    }

    fn s_of_t(&self, t: f64) -> (f64, f64) {
        let t = t.clamp(0.0, self.duration);
        let (a, ta, vp, tt) = (self.accel, self.t_accel, self.peak, self.duration);
        if t < ta {
            (0.5 * a * t * t, a * t)
        } else if t <= tt - ta {
            (0.5 * a * ta * ta + vp * (t - ta), vp)
        } else {
            let r = tt - t;
            (self.length - 0.5 * a * r * r, a * r)
        }
    }

    /// Joint positions and velocities at time `t` (clamped to the trajectory).
    pub fn sample(&self, t: f64) -> (Vec<f64>, Vec<f64>) {
        let n = self.waypoints[0].len();
        if self.length <= 0.0 {
            return (self.waypoints[0].clone(), vec![0.0; n]);
        }
        let (s, sdot) = self.s_of_t(t);
        let seg = match self.s_at.iter().position(|&x| x > s) {
            Some(0) => 0,
            Some(i) => i - 1,
            None => self.s_at.len() - 2,
        };
        let (s0, s1) = (self.s_at[seg], self.s_at[seg + 1]);
        let (a, b) = (&self.waypoints[seg], &self.waypoints[seg + 1]);
        let span = (s1 - s0).max(1e-12);
        let u = ((s - s0) / span).clamp(0.0, 1.0);
        let q = a.iter().zip(b).map(|(x, y)| x + (y - x) * u).collect();
        let qd = a.iter().zip(b).map(|(x, y)| (y - x) / span * sdot).collect();
        (q, qd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stays_within_velocity_limits_and_ends_at_rest() {
        let path = vec![vec![0.0, 0.0], vec![1.0, -0.5], vec![1.2, 2.0], vec![1.2, 2.0001]];
        let vmax = [0.8, 1.5];
        let traj = Trajectory::new(path.clone(), &vmax, 4.0);
        let n = 2000;
        for k in 0..=n {
            let t = traj.duration() * k as f64 / n as f64;
            let (_, qd) = traj.sample(t);
            for (v, m) in qd.iter().zip(vmax) {
                assert!(v.abs() <= m + 1e-9, "{v} exceeds {m} at t {t}");
            }
        }
        let (q0, v0) = traj.sample(0.0);
        let (q1, v1) = traj.sample(traj.duration());
        assert_eq!(q0, path[0]);
        assert!(q1.iter().zip(&path[3]).all(|(a, b)| (a - b).abs() < 1e-12));
        assert!(v0.iter().chain(&v1).all(|v| v.abs() < 1e-9));
        // The slowest joint at full speed bounds the duration from below.
        assert!(traj.duration() >= 2.5 / 1.5);
    }

    #[test]
    fn a_single_point_has_zero_duration() {
        let traj = Trajectory::new(vec![vec![0.3]], &[1.0], 4.0);
        assert_eq!(traj.duration(), 0.0);
        assert_eq!(traj.sample(1.0), (vec![0.3], vec![0.0]));
    }
}
