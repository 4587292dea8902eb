//! What a policy is to the episode runner: observations in, keyframe actions out.

use crate::demo::Observation;
use crate::execute::Keyframe;

pub trait Policy {
    /// A name for result files, e.g. `scripted` or `transporter:ckpt/open_drawer`.
    fn name(&self) -> String;
    /// Called before each episode.
    fn reset(&mut self) {}
    /// The next keyframe for this observation, or why there is none.
    fn act(&mut self, observation: &Observation) -> Result<Keyframe, String>;
}
