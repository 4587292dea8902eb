//! Placing objects inside a spawn rectangle of the task frame, as RLBench's SpawnBoundary does.

use rand::Rng;

/// A rectangle of the task frame objects are spawned in.
#[derive(Debug, Clone, Copy)]
pub struct SpawnArea {
    pub min: [f64; 2],
    pub max: [f64; 2],
}

impl SpawnArea {
    pub fn area(&self) -> f64 {
        (self.max[0] - self.min[0]) * (self.max[1] - self.min[1])
    }
    fn sample(&self, rng: &mut impl Rng) -> [f64; 2] {
        [rng.random_range(self.min[0]..self.max[0]), rng.random_range(self.min[1]..self.max[1])]
    }
}

/// `n` points, each in an area chosen with probability proportional to its size, at least
/// `min_distance` from every other and from `taken`; each with a yaw in [-pi, pi).
/// Returns `None` if the areas are too crowded (the caller resamples the scene).
pub fn spawn(
    rng: &mut impl Rng,
    areas: &[SpawnArea],
    n: usize,
    min_distance: f64,
    taken: &[[f64; 2]],
) -> Option<Vec<([f64; 2], f64)>> {
    let total: f64 = areas.iter().map(|a| a.area()).sum();
    let mut placed: Vec<([f64; 2], f64)> = Vec::with_capacity(n);
    for _ in 0..n {
        let mut ok = None;
        for _ in 0..100 {
            let mut pick = rng.random_range(0.0..total);
            let area = areas.iter().find(|a| {
                pick -= a.area();
                pick < 0.0
            });
            let p = area.unwrap_or(&areas[areas.len() - 1]).sample(rng);
            let far = |q: &[f64; 2]| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt() >= min_distance;
            if placed.iter().all(|(q, _)| far(q)) && taken.iter().all(far) {
                ok = Some(p);
                break;
            }
        }
        placed.push((ok?, rng.random_range(-std::f64::consts::PI..std::f64::consts::PI)));
    }
    Some(placed)
}
