//! Offline evaluation on recorded demos: the policy's own proposal (free coarse-to-fine argmax,
//! not teacher-forced) on the observation each keyframe of a demo starts from, against the
//! keyframe the demo took from there.
//!
//! Why: the held-out curves choose every level's cell inside the label's parent and read the
//! open / collide heads there, so they cannot say what the policy would do on that observation.
//! Run on test-split demos recorded on the evaluation's seeds, this separates a proposal that is
//! wrong on the demo's own observation from one that is wrong only after the policy's earlier
//! actions changed the scene (the episode's observation), by keyframe.

use crate::act::TransporterPolicy;
use crate::data::task_demo_stream;
use harness::demo::{Sample, Split};
use harness::math::rotation_angle_between;
use serde::Serialize;
use std::path::Path;

/// One keyframe of one demo: what the demo did from its observation, and what the policy
/// proposed for the same observation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KeyframeProposal {
    /// The demo file's name.
    pub demo: String,
    /// The keyframe's index in its demo (the episode step the observation belongs to).
    pub keyframe: usize,
    /// The keyframe's name in the task's script (e.g. `grasp`, `release`).
    pub name: String,
    /// The observation's gripper state, as the policy reads it.
    pub observed_open: bool,
    /// The tool position the demo reached (the label's source), in metres.
    pub demo_position: [f64; 3],
    pub demo_open: bool,
    pub proposed_position: [f64; 3],
    pub proposed_quaternion_xyzw: [f64; 4],
    pub proposed_open: bool,
    pub proposed_ignore_collisions: bool,
    /// Distance between the proposed and the demo's positions (m).
    pub translation_error: f64,
    /// Angle between the proposed and the demo's tool rotations (degrees).
    pub rotation_error_deg: f64,
}

/// The policy's proposals on every keyframe observation of `task`'s `split` demos under `dir`
/// (or `dir/TASK`), in file and keyframe order. A file that cannot be read is the error, naming
/// it; no keyframe at all is an error too.
pub fn propose_on_demos(
    policy: &TransporterPolicy,
    dir: &Path,
    task: &str,
    split: Split,
) -> Result<Vec<KeyframeProposal>, String> {
    let (dir, stream) = task_demo_stream(dir, task, split)?;
    let samples: Vec<Sample> = stream.collect::<Result<_, _>>().map_err(|e| e.to_string())?;
    if samples.is_empty() {
        return Err(format!("{}: no {} keyframes of {task}", dir.display(), split.name()));
    }
    // Eight observations per forward pass: a batch gives each observation the keyframe it
    // would get alone (`act_batch`).
    let mut out = Vec::with_capacity(samples.len());
    for chunk in samples.chunks(8) {
        let observations: Vec<_> = chunk.iter().map(|s| s.observation.clone()).collect();
        for (s, k) in chunk.iter().zip(policy.act_batch(&observations)) {
            out.push(proposal(s, &k));
        }
    }
    Ok(out)
}

fn proposal(s: &Sample, k: &harness::execute::Keyframe) -> KeyframeProposal {
    let q = k.pose.rotation.normalize();
    KeyframeProposal {
        demo: s.file.file_name().map_or_else(|| s.file.display().to_string(), |n| n.to_string_lossy().into_owned()),
        keyframe: s.index,
        name: s.action.name.clone(),
        observed_open: s.observation.gripper_open,
        demo_position: s.reached_pose.translation.to_array(),
        demo_open: s.action.gripper_open > 0.5,
        proposed_position: k.pose.translation.to_array(),
        proposed_quaternion_xyzw: [q.x, q.y, q.z, q.w],
        proposed_open: k.gripper_open > 0.5,
        proposed_ignore_collisions: k.ignore_collisions,
        translation_error: k.pose.translation.distance(s.reached_pose.translation),
        rotation_error_deg: rotation_angle_between(q, s.reached_pose.rotation.normalize()).to_degrees(),
    }
}

/// One keyframe index's proposals over all demos.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KeyframeSummary {
    pub keyframe: usize,
    pub name: String,
    pub demos: usize,
    /// The share whose open / close choice is the demo's.
    pub open_agrees: f64,
    /// How many demos open the gripper at this keyframe, and how many of the policy's
    /// proposals do.
    pub demo_opens: usize,
    pub proposed_opens: usize,
    pub median_translation_error: f64,
    /// The share within `within` metres of the demo's position.
    pub translation_within: f64,
    pub median_rotation_error_deg: f64,
}

/// Per keyframe index, in index order: agreement of the open choice, the translation and
/// rotation errors' medians, and the share of proposals within `within` metres (a cell, say).
pub fn summarize(rows: &[KeyframeProposal], within: f64) -> Vec<KeyframeSummary> {
    let last = rows.iter().map(|r| r.keyframe).max();
    let mut out = Vec::new();
    for k in 0..=last.unwrap_or(0) {
        let at: Vec<&KeyframeProposal> = rows.iter().filter(|r| r.keyframe == k).collect();
        if at.is_empty() {
            continue;
        }
        let n = at.len();
        let share = |f: &dyn Fn(&KeyframeProposal) -> bool| at.iter().filter(|r| f(r)).count() as f64 / n as f64;
        out.push(KeyframeSummary {
            keyframe: k,
            name: at[0].name.clone(),
            demos: n,
            open_agrees: share(&|r| r.proposed_open == r.demo_open),
            demo_opens: at.iter().filter(|r| r.demo_open).count(),
            proposed_opens: at.iter().filter(|r| r.proposed_open).count(),
            median_translation_error: median(at.iter().map(|r| r.translation_error).collect()),
            translation_within: share(&|r| r.translation_error <= within),
            median_rotation_error_deg: median(at.iter().map(|r| r.rotation_error_deg).collect()),
        });
    }
    out
}

/// The median (the mean of the two middle values for an even count); NaN for no values.
fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// The summary as a Markdown table, `within` named in its header (in cm).
pub fn markdown(summary: &[KeyframeSummary], within: f64) -> String {
    let mut s = format!(
        "| keyframe | name | demos | open agrees | demo opens | proposed opens | median translation error (cm) | within {:.1} cm | median rotation error (deg) |\n|---:|---|---:|---:|---:|---:|---:|---:|---:|\n",
        within * 100.0
    );
    for k in summary {
        s.push_str(&format!(
            "| {} | {} | {} | {:.0} % | {} | {} | {:.1} | {:.0} % | {:.0} |\n",
            k.keyframe,
            k.name,
            k.demos,
            k.open_agrees * 100.0,
            k.demo_opens,
            k.proposed_opens,
            k.median_translation_error * 100.0,
            k.translation_within * 100.0,
            k.median_rotation_error_deg
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(keyframe: usize, demo_open: bool, proposed_open: bool, err: f64) -> KeyframeProposal {
        KeyframeProposal {
            demo: format!("d{keyframe}"),
            keyframe,
            name: format!("k{keyframe}"),
            observed_open: true,
            demo_position: [0.0; 3],
            demo_open,
            proposed_position: [err, 0.0, 0.0],
            proposed_quaternion_xyzw: [0.0, 0.0, 0.0, 1.0],
            proposed_open,
            proposed_ignore_collisions: false,
            translation_error: err,
            rotation_error_deg: 10.0 * keyframe as f64,
        }
    }

    #[test]
    fn the_summary_counts_each_keyframe_on_its_own_and_skips_missing_indices() {
        let rows = [
            row(0, true, true, 0.01),
            row(0, true, false, 0.03),
            row(2, false, false, 0.02),
            row(2, true, false, 0.05),
            row(2, true, true, 0.10),
        ];
        let s = summarize(&rows, 0.021);
        assert_eq!(s.iter().map(|k| k.keyframe).collect::<Vec<_>>(), [0, 2], "no row for keyframe 1");
        assert_eq!((s[0].demos, s[0].demo_opens, s[0].proposed_opens), (2, 2, 1));
        assert!((s[0].open_agrees - 0.5).abs() < 1e-12);
        // An even count's median is the mean of the middle two.
        assert!((s[0].median_translation_error - 0.02).abs() < 1e-12);
        assert!((s[0].translation_within - 0.5).abs() < 1e-12);
        assert_eq!((s[1].demos, s[1].demo_opens, s[1].proposed_opens), (3, 2, 1));
        assert!((s[1].open_agrees - 2.0 / 3.0).abs() < 1e-12);
        assert!((s[1].median_translation_error - 0.05).abs() < 1e-12);
        assert!((s[1].translation_within - 1.0 / 3.0).abs() < 1e-12);
        assert!((s[1].median_rotation_error_deg - 20.0).abs() < 1e-12);
        assert!(summarize(&[], 0.02).is_empty(), "no rows, no keyframes");
        assert!(markdown(&s, 0.021).contains("| 2 | k2 | 3 | 67 % | 2 | 1 | 5.0 | 33 % | 20 |"));
    }
}
