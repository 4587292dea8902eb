//! The model's sizes, in one `Config` with two presets.

use burn::config::Config;

/// Every size of the Keyframe Transporter. Level 0 is the coarsest.
#[derive(Config, Debug, PartialEq)]
pub struct KeyframeTransporterConfig {
    /// Coarse-to-fine levels.
    pub levels: usize,
    /// Scene grid cells per side at the finest level (the key network's input).
    pub scene_res: usize,
    /// Side of the workspace cube (m); PerAct's scene bounds are 1 m.
    #[config(default = 1.0)]
    pub workspace: f64,
    /// In-hand crop cells per side at the finest level (odd, so the tool centre is a cell centre).
    pub crop_res: usize,
    /// HEALPix SO(3) recursion level of level 0; each finer level adds one (x8 rotations).
    pub rotation_recursion: u8,
    /// Feature width of the key and query networks' outputs.
    pub features: usize,
    /// Channels of the U-Net stages, finest first; also fixes the number of stages.
    pub unet_channels: Vec<usize>,
    /// Input channels of the voxel grids (harness::voxel: RGB, occupancy, offsets).
    #[config(default = 7)]
    pub in_channels: usize,
    /// Hidden width of the open / ignore-collision head.
    #[config(default = 256)]
    pub head_hidden: usize,
    /// Weight of the in-hand mask loss.
    #[config(default = 1.0)]
    pub mask_weight: f64,
    /// Ablation switches.
    #[config(default = true)]
    pub use_mask: bool,
    #[config(default = true)]
    pub augment: bool,
    /// Learning rate of Adam.
    #[config(default = 1e-4)]
    pub learning_rate: f64,
    #[config(default = 4)]
    pub batch_size: usize,
}

impl KeyframeTransporterConfig {
    /// The paper's scale: 3 levels, 24^3 -> 48^3 -> 96^3 translations over the 1 m workspace,
    /// 576 -> 4,608 -> 36,864 rotations, a 33^3 in-hand crop (32^3 made odd), 64 features.
    pub fn paper() -> Self {
        Self::new(3, 96, 33, 1, 64, vec![32, 64, 128, 256])
    }

    /// Trains on a 2-core CPU in minutes: 2 levels, 12^3 -> 24^3 translations (8.3 then 4.2 cm
    /// cells), 72 -> 576 rotations (60 then 30 degrees), a 9^3 in-hand crop (37.5 cm), 16
    /// features, U-Net stages of 16 and 32 channels.
    pub fn cpu_small() -> Self {
        Self::new(2, 24, 9, 0, 16, vec![16, 32]).with_head_hidden(64).with_learning_rate(1e-3)
    }

    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "paper" => Some(Self::paper()),
            "cpu-small" => Some(Self::cpu_small()),
            _ => None,
        }
    }

    /// Translation cells per side at `level`.
    pub fn translation_res(&self, level: usize) -> usize {
        self.scene_res >> (self.levels - 1 - level)
    }

    /// Query kernel cells per side at `level` (odd sizes halve as 33 -> 17 -> 9).
    pub fn kernel_res(&self, level: usize) -> usize {
        let mut k = self.crop_res;
        for _ in level + 1..self.levels {
            k = k.div_ceil(2);
        }
        k
    }

    /// Cell size (m) at `level`.
    pub fn cell(&self, level: usize) -> f64 {
        self.workspace / self.translation_res(level) as f64
    }

    pub fn validate(&self) -> Result<(), String> {
        if self.levels == 0 {
            return Err("levels must be at least 1".into());
        }
        if self.levels > self.unet_channels.len() + 1 {
            return Err(format!("{} levels need at least {} U-Net stages", self.levels, self.levels - 1));
        }
        let stride = 1usize << (self.unet_channels.len() - 1);
        if self.scene_res % stride != 0 {
            return Err(format!(
                "scene_res {} must be a multiple of the U-Net's total stride {stride}",
                self.scene_res
            ));
        }
        if self.crop_res % 2 == 0 {
            return Err(format!("crop_res {} must be odd", self.crop_res));
        }
        if self.features == 0 || self.in_channels == 0 {
            return Err("features and in_channels must be positive".into());
        }
        Ok(())
    }
}
