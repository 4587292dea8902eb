//! light_bulb_in: take the bulb from the holder of the named colour and screw it into the lamp.
//!
//! **The task.** A lamp stands on the table with an empty socket on top, and two bulbs stand
//! in two coloured holders. The robot grasps the target bulb's glass from above, lifts it over
//! the lamp, lowers its neck into the socket while turning the wrist by 166 degrees (RLBench's
//! "screwing": there is no thread, only the placement and the turn) and lets go; the bulb
//! settles with its glass on the socket's rim and its neck inside. RLBench's 20 variations name
//! the holder's colour by the colour list (variation v: colour v, 0 red); the target is the
//! first bulb in even variations and the second in odd ones, as RLBench's `index % 2`.
//!
//! **Randomized.** The task yaw (full turn) and position; both holders, each with its bulb,
//! placed by the spawn rules in the 0.333 x 0.298 m boundary beside the lamp (yaw +-180 deg,
//! 1 cm apart at least); the other holder's colour (any but the target's).
//!
//! **Success.** The target bulb overlaps RLBench's success box on the socket's axis (0.02 x
//! 0.02 m, from 0.279 to 0.314 m above the table, the lower half of the socket's inside), and
//! the gripper holds nothing.
//!
//! The bulb weighs 1.0 kg as RLBench's `bulb_phys`. It is carried attached to the gripper, so
//! the weight matters only once it is let go onto the socket.

use crate::colors;
use crate::frames::{grip, top_down};
use crate::sampling::{Boundary, Footprint, Spawner, FULL_TURN};
use harness::conditions::{Check, Condition, Region};
use harness::execute::Keyframe;
use harness::geometry::Geometry;
use harness::math::{DPose3, DVec3};
use harness::props::PropModel;
use harness::scene::SceneBuilder;
use harness::task::{DemoStep, Scene, Task, TaskError};
use harness::world::{BodyKind, ObjectSpec};
use rand_chacha::ChaCha8Rng;

pub struct LightBulbIn;

/// The lamp's base centre in T and the socket's rim above the table (prop file).
const LAMP_XY: [f64; 2] = [0.033, 0.002];
const SOCKET_RIM: f64 = 0.333;
/// The socket staves' inner faces from the axis, where the glass comes to rest.
const SOCKET_INNER: f64 = 0.0185;
const HOLDER_RADIUS: f64 = 0.0495;
/// The top of a holder's disc, on which a bulb's neck stands.
const HOLDER_TOP: f64 = 0.018;
const HOLDER_BOUNDARY: Boundary = Boundary::new([-0.166, 0.106], [0.166, 0.404]);
/// The bulb, in its own frame whose origin is the glass sphere's centre: the sphere, and the
/// neck below it (RLBench's collision shape: 0.068 m sphere over a 0.033 x 0.049 m cylinder,
/// 0.106 m tall in all).
const GLASS_RADIUS: f64 = 0.034;
const NECK_RADIUS: f64 = 0.0165;
const NECK_LENGTH: f64 = 0.049;
const BULB_HEIGHT: f64 = 0.106;
const BULB_MASS: f64 = 1.0;
/// RLBench's success box: 0.02 x 0.02 m, z 0.279 to 0.314.
const SUCCESS_Z: (f64, f64) = (0.279, 0.314);
const SUCCESS_HALF: f64 = 0.01;
/// The tool centre above the glass centre when grasping (RLBench re-places w1 1 cm above it).
const GRASP_ABOVE_GLASS: f64 = 0.01;
/// The wrist's turn while lowering the neck into the socket ("screwing"; clockwise seen from
/// above), and the carrying height of the tool centre, with the neck 2.5 cm over the rim.
const SCREW_TURN_DEG: f64 = 166.0;
const CARRY_ABOVE_RIM: f64 = 0.025;
/// How far the neck's end is already inside the socket before the screwing turn.
const MOUTH_DEPTH: f64 = 0.005;
/// How far above its resting height the bulb is let go.
const RELEASE_DROP: f64 = 0.003;

/// The glass's centre above the neck's end.
const fn glass_above_neck_end() -> f64 {
    BULB_HEIGHT - GLASS_RADIUS
}

fn bulb_parts() -> Vec<(Geometry, DPose3)> {
    let neck_centre = -glass_above_neck_end() + NECK_LENGTH / 2.0;
    vec![
        (Geometry::Sphere { radius: GLASS_RADIUS }, DPose3::IDENTITY),
        (
            Geometry::Cylinder { radius: NECK_RADIUS, half_length: NECK_LENGTH / 2.0 },
            DPose3::from_translation(DVec3::new(0.0, 0.0, neck_centre)),
        ),
    ]
}

/// The glass centre's height when the bulb rests in the socket: the sphere on the staves'
/// inner edges.
fn resting_glass_z() -> f64 {
    SOCKET_RIM + (GLASS_RADIUS * GLASS_RADIUS - SOCKET_INNER * SOCKET_INNER).sqrt()
}

impl Task for LightBulbIn {
    fn name(&self) -> &'static str {
        "light_bulb_in"
    }

    fn description(&self) -> &'static str {
        "screw the bulb from the holder of the named colour into the lamp"
    }

    /// The lamp's base and the holders' boundary.
    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([-0.166, -0.045], [0.166, 0.404])
    }

    fn variation_count(&self) -> usize {
        colors::COLORS.len()
    }

    fn build(
        &self,
        world: &mut SceneBuilder,
        t: &DPose3,
        variation: usize,
        rng: &mut ChaCha8Rng,
    ) -> Result<Scene, TaskError> {
        let lamp = PropModel::builtin("lamp.urdf")?;
        let holder = PropModel::builtin("bulb_holder.urdf")?;
        world.add_prop(
            "lamp",
            &lamp,
            *t * DPose3::from_translation(DVec3::new(LAMP_XY[0], LAMP_XY[1], 0.0)),
            true,
            &[],
            &[],
        );
        let mut spawner = Spawner::new(&[HOLDER_BOUNDARY]);
        let mut places = Vec::new();
        for i in 0..2 {
            let p = spawner
                .sample(rng, Footprint::Disc(HOLDER_RADIUS), FULL_TURN, 0.01)
                .map_err(|e| e.infeasible(self.name(), &format!("bulb holder {i}")))?;
            places.push(p);
        }
        let target_index = variation % 2;
        let color_name = colors::COLORS[variation].0;
        let distractor = colors::other(rng, &[variation]);
        let glass_z = HOLDER_TOP + glass_above_neck_end();
        let mut bulbs = Vec::new();
        for (i, p) in places.iter().enumerate() {
            let color = colors::rgba(if i == target_index { variation } else { distractor });
            world.add_prop(&format!("holder_{i}"), &holder, p.pose(t, 0.0), true, &[], &[("holder", color)]);
            bulbs.push(world.add_object(ObjectSpec {
                name: format!("bulb_{i}"),
                parts: bulb_parts(),
                pose: p.pose(t, glass_z),
                kind: BodyKind::Dynamic,
                mass: BULB_MASS,
                friction: 0.6,
                rgba: [0.95, 0.95, 0.9, 1.0],
                graspable: true,
            }));
        }
        let in_socket = Region::world_box(
            *t * DPose3::from_translation(DVec3::new(LAMP_XY[0], LAMP_XY[1], (SUCCESS_Z.0 + SUCCESS_Z.1) / 2.0)),
            DVec3::new(SUCCESS_HALF, SUCCESS_HALF, (SUCCESS_Z.1 - SUCCESS_Z.0) / 2.0),
        );

        let [bx, by] = places[target_index].xy;
        // Clockwise seen from above by 166 degrees, from +83 to -83 degrees, so that the wrist
        // turns evenly about its middle.
        let half_turn = SCREW_TURN_DEG.to_radians() / 2.0;
        let (start, end) = (top_down(half_turn), top_down(-half_turn));
        let tcp_for_glass = |z: f64| z + GRASP_ABOVE_GLASS;
        let grasp_z = tcp_for_glass(glass_z);
        let neck_end_at = |neck_end: f64| tcp_for_glass(neck_end + glass_above_neck_end());
        let carry_z = neck_end_at(SOCKET_RIM + CARRY_ABOVE_RIM);
        let mouth_z = neck_end_at(SOCKET_RIM - MOUTH_DEPTH);
        let release_z = tcp_for_glass(resting_glass_z() + RELEASE_DROP);
        let [lx, ly] = LAMP_XY;
        Ok(Scene {
            descriptions: vec![
                format!("screw in the {color_name} light bulb"),
                format!("screw the light bulb from the {color_name} holder into the lamp"),
                format!(
                    "pick up the light bulb from the {color_name} stand, lift it up to just above the lamp, then \
                     screw it down into the lamp in a clockwise fashion"
                ),
                format!("put the light bulb from the {color_name} casing into the lamp"),
            ],
            checks: vec![
                Check::new(
                    format!("the {color_name} holder's bulb in the socket"),
                    Condition::detected(bulbs[target_index], in_socket),
                ),
                Check::new("nothing grasped", Condition::NothingGrasped),
            ],
            demo: vec![
                DemoStep::new(
                    &format!("above the {color_name} holder's bulb"),
                    Keyframe::planned(grip(t, [bx, by, grasp_z + 0.15], start), 1.0, false),
                ),
                DemoStep::new("grasp the glass", Keyframe::linear(grip(t, [bx, by, grasp_z], start), 0.0, true)),
                DemoStep::new("lift", Keyframe::linear(grip(t, [bx, by, carry_z], start), 0.0, true)),
                DemoStep::new("above the lamp", Keyframe::planned(grip(t, [lx, ly, carry_z], start), 0.0, false)),
                DemoStep::new(
                    "into the socket's mouth",
                    Keyframe::linear(grip(t, [lx, ly, mouth_z], start), 0.0, true),
                ),
                DemoStep::new("screw in and release", Keyframe::linear(grip(t, [lx, ly, release_z], end), 1.0, true)),
            ],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_resting_bulb_reaches_into_the_success_box_but_not_the_socket_floor() {
        let neck_end = resting_glass_z() - glass_above_neck_end();
        assert!(neck_end > 0.273 + 0.005, "the neck's end at {neck_end} is on the socket's floor");
        assert!(neck_end < SUCCESS_Z.1 - 0.01, "the neck's end at {neck_end} barely enters the success box");
        // The glass rests on the staves, not on the lamp's base.
        assert!(resting_glass_z() - GLASS_RADIUS < SOCKET_RIM);
        assert!(NECK_RADIUS + 0.0015 < SOCKET_INNER);
    }

    #[test]
    fn the_bulb_is_106mm_tall_from_the_necks_end_to_the_glass_top() {
        let parts = bulb_parts();
        let Geometry::Cylinder { half_length, .. } = parts[1].0 else { panic!("the neck is a cylinder") };
        let bottom = parts[1].1.translation.z - half_length;
        assert!((GLASS_RADIUS - bottom - 0.106).abs() < 1e-12);
        assert!(parts[1].1.translation.z + half_length > -GLASS_RADIUS, "the neck reaches into the glass");
    }
}
