//! The Coarse-to-Fine 3D Keyframe Transporter. Not implemented yet.
