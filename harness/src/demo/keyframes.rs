//! Keyframe discovery from a dense recording, exactly as PerAct does it (rlbench18.md 1.5).

/// Joint speed (rad/s) at or below which the arm counts as stopped.
pub const STOPPED_VELOCITY: f64 = 0.1;
/// Frames after a stop during which no new stop is detected.
pub const STOPPED_BUFFER: i32 = 4;

/// Indices of the keyframes among `n` dense frames, given each frame's binary gripper state
/// and arm joint velocities.
pub fn discover(gripper_open: &[bool], joint_velocities: &[Vec<f64>]) -> Vec<usize> {
    let n = gripper_open.len().min(joint_velocities.len());
    let mut keyframes = Vec::new();
    let mut buffer: i32 = 0;
    for i in 0..n {
        let stopped = {
            let small = joint_velocities[i].iter().all(|v| v.abs() <= STOPPED_VELOCITY);
            let same_gripper = i >= 2
                && i + 2 < n
                && gripper_open[i] == gripper_open[i + 1]
                && gripper_open[i] == gripper_open[i - 1]
                && gripper_open[i] == gripper_open[i - 2];
            small && buffer <= 0 && i + 2 != n && same_gripper
        };
        buffer = if stopped { STOPPED_BUFFER } else { buffer - 1 };
        let changed = i > 0 && gripper_open[i] != gripper_open[i - 1];
        if i != 0 && (changed || i + 1 == n || stopped) {
            keyframes.push(i);
        }
    }
    if keyframes.len() >= 2 && keyframes[keyframes.len() - 1] == keyframes[keyframes.len() - 2] + 1 {
        let last = keyframes.len() - 2;
        keyframes.remove(last);
    }
    keyframes
}

#[cfg(test)]
mod tests {
    use super::*;

    fn still(n: usize) -> Vec<Vec<f64>> {
        vec![vec![0.0; 6]; n]
    }

    #[test]
    fn a_gripper_change_is_a_keyframe() {
        let mut open = vec![true; 12];
        for o in open.iter_mut().skip(6) {
            *o = false;
        }
        let mut v = vec![vec![1.0; 6]; 12];
        v[11] = vec![0.0; 6];
        assert_eq!(discover(&open, &v), vec![6, 11]);
    }

    #[test]
    fn stops_are_keyframes_with_a_refractory_buffer() {
        let open = vec![true; 20];
        let mut v = vec![vec![1.0; 6]; 20];
        // At rest for frames 5 to 7: only the first counts, the buffer hides the others.
        for f in [5, 6, 7, 14] {
            v[f] = vec![0.0; 6];
        }
        assert_eq!(discover(&open, &v), vec![5, 14, 19]);
    }

    #[test]
    fn the_second_to_last_of_two_adjacent_final_keyframes_is_dropped() {
        let mut open = vec![true; 10];
        open[8] = false;
        open[9] = false;
        assert_eq!(discover(&open, &still(10)), vec![2, 9]);
    }
}
