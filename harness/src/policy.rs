//! What a policy is to the episode loop: observations in, keyframe actions out.

use crate::execute::Keyframe;
use crate::observation::Observation;
use crate::task::TaskInstance;

pub trait Policy {
    /// A name for result files, e.g. `scripted` or `transporter:ckpt/open_drawer`.
    fn name(&self) -> String;
    /// Called before each episode with the freshly built episode. Privileged: only reference
    /// policies (the scripted oracle, replay) may read more than its seed and variation.
    fn reset(&mut self, _episode: &TaskInstance) {}
    /// Whether `act` looks at camera images (if not, observations carry none and nothing is
    /// rendered).
    fn needs_images(&self) -> bool {
        true
    }
    /// The next keyframe for this observation, or why there is none. A learned policy returns
    /// [`crate::env::Action::keyframe`]s (RLBench's motion); scripts may use richer keyframes.
    fn act(&mut self, observation: &Observation) -> Result<Keyframe, String>;
}
