//! RRT-connect in joint space, edge checking at a fixed resolution, and path shortcutting.
//!
//! Everything random is drawn from a ChaCha generator seeded by the caller, and nothing depends
//! on wall-clock time, so the same seed and scene give the same path.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

#[derive(Debug, Clone, PartialEq)]
pub struct PlannerConfig {
    /// Largest joint step (rad) between two checked configurations on an edge.
    pub edge_resolution: f64,
    /// Longest edge (rad, Euclidean in joint space) a tree grows by in one extension.
    pub extend_step: f64,
    /// Tree extensions before giving up.
    pub max_iterations: usize,
    /// Random shortcut attempts on a found path.
    pub shortcut_attempts: usize,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self { edge_resolution: 0.01, extend_step: 0.35, max_iterations: 4000, shortcut_attempts: 150 }
    }
}

/// Joint-space problem: bounds and a validity test (true = collision-free).
pub struct Problem<'a> {
    pub lower: &'a [f64],
    pub upper: &'a [f64],
    pub valid: &'a dyn Fn(&[f64]) -> bool,
}

#[derive(Debug, Clone, PartialEq)]
pub enum PlanError {
    StartInvalid,
    NoValidGoal,
    Exhausted { iterations: usize },
}

impl std::fmt::Display for PlanError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PlanError::StartInvalid => write!(f, "the start configuration is in collision"),
            PlanError::NoValidGoal => write!(f, "every goal configuration is in collision"),
            PlanError::Exhausted { iterations } => write!(f, "no path found in {iterations} RRT-connect iterations"),
        }
    }
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt()
}

fn lerp(a: &[f64], b: &[f64], t: f64) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x + (y - x) * t).collect()
}

/// Whether the straight joint-space segment is valid at every `resolution` step (both ends
/// included).
pub fn edge_valid(p: &Problem, a: &[f64], b: &[f64], resolution: f64) -> bool {
    let max_step = a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let n = (max_step / resolution).ceil().max(1.0) as usize;
    // Coarse to fine: a collision in the middle of an edge is found after few checks.
    let mut checked = vec![false; n + 1];
    let mut stride = n.next_power_of_two();
    loop {
        for k in (0..=n).step_by(stride) {
            if !checked[k] {
                checked[k] = true;
                if !(p.valid)(&lerp(a, b, k as f64 / n as f64)) {
                    return false;
                }
            }
        }
        if stride == 1 {
            return true;
        }
        stride /= 2;
    }
}

struct Tree {
    nodes: Vec<Vec<f64>>,
    parent: Vec<Option<usize>>,
}

impl Tree {
    fn nearest(&self, q: &[f64]) -> usize {
        let mut best = (0, f64::INFINITY);
        for (i, n) in self.nodes.iter().enumerate() {
            let d = dist(n, q);
            if d < best.1 {
                best = (i, d);
            }
        }
        best.0
    }
    fn add(&mut self, q: Vec<f64>, parent: Option<usize>) -> usize {
        self.nodes.push(q);
        self.parent.push(parent);
        self.nodes.len() - 1
    }
    fn branch(&self, mut i: usize) -> Vec<Vec<f64>> {
        let mut out = vec![self.nodes[i].clone()];
        while let Some(p) = self.parent[i] {
            out.push(self.nodes[p].clone());
            i = p;
        }
        out
    }
}

enum Extend {
    Trapped,
    Advanced(usize),
    Reached(usize),
}

fn extend(t: &mut Tree, p: &Problem, q: &[f64], cfg: &PlannerConfig) -> Extend {
    let near = t.nearest(q);
    let d = dist(&t.nodes[near], q);
    let (target, reached) =
        if d <= cfg.extend_step { (q.to_vec(), true) } else { (lerp(&t.nodes[near], q, cfg.extend_step / d), false) };
    if !edge_valid(p, &t.nodes[near], &target, cfg.edge_resolution) {
        return Extend::Trapped;
    }
    let i = t.add(target, Some(near));
    if reached {
        Extend::Reached(i)
    } else {
        Extend::Advanced(i)
    }
}

/// A valid path from `start` to one of `goals` (tried closest first for a direct edge).
pub fn plan(
    p: &Problem,
    start: &[f64],
    goals: &[Vec<f64>],
    cfg: &PlannerConfig,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<Vec<f64>>, PlanError> {
    if !(p.valid)(start) {
        return Err(PlanError::StartInvalid);
    }
    let valid_goals: Vec<&Vec<f64>> = goals.iter().filter(|g| (p.valid)(g)).collect();
    if valid_goals.is_empty() {
        return Err(PlanError::NoValidGoal);
    }
    for g in &valid_goals {
        if edge_valid(p, start, g, cfg.edge_resolution) {
            return Ok(vec![start.to_vec(), (*g).clone()]);
        }
    }
    let mut a = Tree { nodes: vec![start.to_vec()], parent: vec![None] };
    let mut b = Tree { nodes: Vec::new(), parent: Vec::new() };
    for g in &valid_goals {
        b.add((*g).clone(), None);
    }
    let mut a_is_start = true;
    for _ in 0..cfg.max_iterations {
        let sample: Vec<f64> = p.lower.iter().zip(p.upper).map(|(l, u)| rng.random_range(*l..=*u)).collect();
        let new = match extend(&mut a, p, &sample, cfg) {
            Extend::Trapped => None,
            Extend::Advanced(i) | Extend::Reached(i) => Some(i),
        };
        if let Some(i) = new {
            let target = a.nodes[i].clone();
            loop {
                match extend(&mut b, p, &target, cfg) {
                    Extend::Advanced(_) => continue,
                    Extend::Trapped => break,
                    Extend::Reached(j) => {
                        let mut from_a = a.branch(i);
                        from_a.reverse();
                        let from_b = b.branch(j);
                        let mut path = from_a;
                        path.extend(from_b.into_iter().skip(1));
                        if !a_is_start {
                            path.reverse();
                        }
                        return Ok(shortcut(p, path, cfg, rng));
                    }
                }
            }
        }
        std::mem::swap(&mut a, &mut b);
        a_is_start = !a_is_start;
    }
    Err(PlanError::Exhausted { iterations: cfg.max_iterations })
}

/// Random shortcutting, then dropping waypoints whose neighbours connect directly.
pub fn shortcut(p: &Problem, mut path: Vec<Vec<f64>>, cfg: &PlannerConfig, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
    for _ in 0..cfg.shortcut_attempts {
        if path.len() <= 2 {
            break;
        }
        let i = rng.random_range(0..path.len() - 2);
        let k = rng.random_range(i + 2..path.len());
        if edge_valid(p, &path[i], &path[k], cfg.edge_resolution) {
            path.drain(i + 1..k);
        }
    }
    let mut i = 0;
    while i + 2 < path.len() {
        if edge_valid(p, &path[i], &path[i + 2], cfg.edge_resolution) {
            path.remove(i + 1);
        } else {
            i += 1;
        }
    }
    path
}

/// Checks a whole path at `resolution`.
pub fn path_valid(p: &Problem, path: &[Vec<f64>], resolution: f64) -> bool {
    path.windows(2).all(|w| edge_valid(p, &w[0], &w[1], resolution))
}
