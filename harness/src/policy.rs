//! What a policy is to the episode runner: observations in, keyframe actions out.

use crate::demo::Observation;
use crate::execute::Keyframe;
use crate::task::TaskInstance;

pub trait Policy {
    /// A name for result files, e.g. `scripted` or `transporter:ckpt/open_drawer`.
    fn name(&self) -> String;
    /// Called before each episode with the freshly built episode.
    fn reset(&mut self, _episode: &TaskInstance) {}
    /// Whether `act` looks at camera images (if not, observations carry none and nothing is
    /// rendered).
    fn needs_images(&self) -> bool {
        true
    }
    /// The next keyframe for this observation, or why there is none.
    fn act(&mut self, observation: &Observation) -> Result<Keyframe, String>;
}
