//! Interval estimates for success rates.

/// Wilson score interval at 95% for `k` successes in `n` trials, as fractions.
pub fn wilson95(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let z = 1.959_963_984_540_054_f64;
    let (n, p) = (n as f64, k as f64 / n as f64);
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * ((p * (1.0 - p) + z * z / (4.0 * n)) / n).sqrt() / denom;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        // 0 of 10: [0, 0.2775]; 10 of 10: [0.7225, 1]; 5 of 10: [0.2366, 0.7634].
        let (l, h) = wilson95(0, 10);
        assert!(l == 0.0 && (h - 0.2775).abs() < 1e-3);
        let (l, h) = wilson95(10, 10);
        assert!((l - 0.7225).abs() < 1e-3 && (h - 1.0).abs() < 1e-12);
        let (l, h) = wilson95(5, 10);
        assert!((l - 0.2366).abs() < 1e-3 && (h - 0.7634).abs() < 1e-3);
    }
}
