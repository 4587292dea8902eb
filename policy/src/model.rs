//! The Keyframe Transporter: key and query U-Nets, coarse-to-fine lifted cross-correlation
//! over translations x HEALPix rotations, and the open / ignore-collision head.

use crate::config::{KeyframeTransporterConfig, PROPRIO_INPUTS};
use crate::fast_conv::conv3d_stride1;
use crate::nets::UNet3d;
pub use crate::rotate::rotate_kernels;
use crate::sampling::{rotation_table, SampleTable};
use crate::so3_grid::So3Grid;
use burn::module::Module;
use burn::nn::{Initializer, Linear, LinearConfig};
use burn::tensor::activation::{log_softmax, relu, sigmoid};
use burn::tensor::module::conv3d;
use burn::tensor::ops::ConvOptions;
use burn::tensor::{Device, Tensor, TensorData};

/// Translation candidates per axis at finer levels: the children of the parent's 3^3
/// neighbourhood (policy.md section c, option B).
pub const WINDOW: usize = 6;

#[derive(Module, Debug)]
pub struct KeyframeTransporter {
    key: UNet3d,
    query: UNet3d,
    /// With `proprio`: the gripper state and time to one gain per key feature channel and level.
    proprio_gain: Option<Linear>,
    head1: Linear,
    head2: Linear,
    head3: Linear,
}

/// Rotation grids, candidate lists and sampling tables: fixed by the config, not learned.
pub struct Geometry {
    pub config: KeyframeTransporterConfig,
    pub grids: Vec<So3Grid>,
    /// children[l][r]: rotations of level l + 1 near rotation r of level l.
    pub children: Vec<Vec<Vec<u32>>>,
    /// Level 0: every rotation of its grid applied to the level-0 query kernel.
    pub level0_table: std::sync::Arc<SampleTable>,
    /// Finer levels: the sampling table of each parent rotation's candidates, built on first
    /// use (a forward pass would otherwise rebuild it every time).
    finer_tables: Vec<std::sync::Mutex<std::collections::HashMap<usize, std::sync::Arc<SampleTable>>>>,
}

impl Geometry {
    pub fn new(config: &KeyframeTransporterConfig) -> Self {
        let finest = config.rotation_recursion + config.levels as u8 - 1;
        let g = if config.align_top_down { So3Grid::top_down_alignment(finest) } else { [0.0, 0.0, 0.0, 1.0] };
        let grids: Vec<So3Grid> =
            (0..config.levels).map(|l| So3Grid::new(config.rotation_recursion + l as u8).rotated(g)).collect();
        let children =
            (0..config.levels.saturating_sub(1)).map(|l| grids[l].children_within_spacing(&grids[l + 1])).collect();
        let level0_table = std::sync::Arc::new(rotation_table(&grids[0].rotations, config.kernel_res(0)));
        let finer_tables = (1..config.levels).map(|_| Default::default()).collect();
        Self { config: config.clone(), grids, children, level0_table, finer_tables }
    }

    /// The sampling table of the level-`level` candidates of rotation `parent` of the level above.
    pub fn candidate_table(&self, level: usize, parent: usize) -> std::sync::Arc<SampleTable> {
        let mut cache = self.finer_tables[level - 1].lock().unwrap_or_else(|e| e.into_inner());
        cache
            .entry(parent)
            .or_insert_with(|| {
                let quats: Vec<_> =
                    self.children[level - 1][parent].iter().map(|&r| self.grids[level].rotations[r as usize]).collect();
                std::sync::Arc::new(rotation_table(&quats, self.config.kernel_res(level)))
            })
            .clone()
    }
}

/// A level's choice: translation cell (at that level's resolution) and rotation index.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Choice {
    pub cell: [usize; 3],
    pub rotation: usize,
}

/// A training label: the choice at every level, and the discrete open / collide targets.
#[derive(Debug, Clone, PartialEq)]
pub struct Label {
    pub levels: Vec<Choice>,
    pub open: bool,
    pub ignore_collisions: bool,
}

/// How a level's candidates are laid out in its logits.
#[derive(Debug, Clone, PartialEq)]
pub enum Layout {
    /// Level 0: every rotation of the grid times every cell of a `res`^3 grid, index
    /// `rotation * res^3 + cell`.
    Dense { res: usize, rotations: usize },
    /// Finer levels: the listed rotations times a [`WINDOW`]^3 window of cells starting at
    /// `start` (which may reach past the grid), index `position * WINDOW^3 + window cell`.
    Window { start: [i64; 3], rotations: Vec<u32> },
}

/// One level's scores over its candidates, and where each candidate points.
pub struct LevelScores {
    /// Log-probabilities over the candidates, shape [n].
    pub log_probs: Tensor<1>,
    /// Where each candidate points; a window cell past the grid points at the border cell and
    /// has a log-probability of about -1e9.
    pub candidates: Vec<Choice>,
    pub layout: Layout,
}

impl LevelScores {
    pub fn argmax(&self) -> Choice {
        let i = self.log_probs.clone().argmax(0).into_scalar::<i64>() as usize;
        self.candidates[i]
    }

    /// The logit index of `c`, computed from the layout: a search of `candidates` would find
    /// a masked duplicate first when `c` lies in a border cell.
    pub fn index_of(&self, c: &Choice) -> Option<usize> {
        match &self.layout {
            Layout::Dense { res, rotations } => {
                if c.rotation >= *rotations || c.cell.iter().any(|&x| x >= *res) {
                    return None;
                }
                let [x, y, z] = c.cell;
                Some(((c.rotation * res + x) * res + y) * res + z)
            }
            Layout::Window { start, rotations } => {
                let position = rotations.iter().position(|&r| r as usize == c.rotation)?;
                let mut offset = [0usize; 3];
                for a in 0..3 {
                    let d = c.cell[a] as i64 - start[a];
                    if !(0..WINDOW as i64).contains(&d) {
                        return None;
                    }
                    offset[a] = d as usize;
                }
                let [x, y, z] = offset;
                Some(((position * WINDOW + x) * WINDOW + y) * WINDOW + z)
            }
        }
    }
}

pub struct Output {
    pub levels: Vec<LevelScores>,
    /// Log-probabilities of [closed, open] and [respect, ignore] collisions.
    pub open: Tensor<1>,
    pub collide: Tensor<1>,
    /// Mask logits over the in-hand crop, [crop^3], when the mask is used.
    pub mask_logits: Option<Tensor<1>>,
}

fn float_tensor<const D: usize>(values: Vec<f32>, shape: [usize; D], device: &Device) -> Tensor<D> {
    Tensor::from_data(TensorData::new(values, shape), device)
}

/// Level-0 scores: every rotated kernel correlated with the whole key grid (one conv3d whose
/// output channels are the rotations). Logit index = rotation * T^3 + cell.
pub fn correlate_dense(key: Tensor<4>, kernels: Tensor<5>) -> Tensor<1> {
    let [_, _, k, _, _] = kernels.dims();
    let out = conv3d_stride1(key.unsqueeze::<5>(), kernels, None, k / 2);
    let n = out.dims().iter().product::<usize>();
    out.reshape([n])
}

/// Finer-level scores: `kernels` correlated with the cells `start .. start + WINDOW` of `key`
/// (per axis; may reach past the grid, where the key is zero). Logit index =
/// rotation * WINDOW^3 + window cell.
pub fn correlate_window(key: Tensor<4>, kernels: Tensor<5>, start: [i64; 3]) -> Tensor<1> {
    let [c, t, _, _] = key.dims();
    let [_, _, k, _, _] = kernels.dims();
    let h = (k / 2) as i64;
    let span = WINDOW + k - 1;
    // The region the window's scores read, cells start - h .. start - h + span per axis: the
    // part inside the grid, sliced, then zeros for the part outside (only the region is
    // padded, not the whole grid).
    let mut inside = [0..0, 0..0, 0..0];
    let mut pads = [(0usize, 0usize); 3];
    for a in 0..3 {
        let lo = start[a] - h;
        let hi = lo + span as i64;
        let (from, to) = (lo.clamp(0, t as i64), hi.clamp(0, t as i64));
        if from >= to {
            // The whole region lies outside the grid, where the key is zero.
            let out = kernels.dims()[0] * WINDOW.pow(3);
            return Tensor::zeros([out], &key.device());
        }
        inside[a] = from as usize..to as usize;
        pads[a] = ((from - lo) as usize, (hi - to) as usize);
    }
    let [x, y, z] = inside;
    let region = key.slice([0..c, x, y, z]).pad(pads, burn::tensor::ops::PadMode::Constant(0.0));
    let out = conv3d_stride1(region.unsqueeze::<5>(), kernels, None, 0);
    let n = out.dims().iter().product::<usize>();
    out.reshape([n])
}

/// Average of `m` ([B, 1, n, n, n]) over the 3x3x3 cells around each stride-2 cell, the same
/// geometry as the U-Net's downsampling (33 -> 17 -> 9).
fn pool_mask(m: Tensor<5>, device: &Device) -> Tensor<5> {
    let w: Tensor<5> = Tensor::ones([1, 1, 3, 3, 3], device) / 27.0;
    conv3d(m, w, None, ConvOptions::new([2, 2, 2], [1, 1, 1], [1, 1, 1], 1))
}

/// One sample's share of a batched U-Net pass: key features per level [C, T, T, T] (scaled by
/// the proprio gains), query features per level [C, k, k, k] (multiplied by the mask) and the
/// mask logits [Q^3].
pub struct SampleFeatures {
    pub keys: Vec<Tensor<4>>,
    pub queries: Vec<Tensor<4>>,
    pub mask_logits: Option<Tensor<1>>,
}

impl KeyframeTransporter {
    pub fn new(config: &KeyframeTransporterConfig, device: &Device) -> Self {
        let levels = config.levels;
        let taps: Vec<usize> = (0..levels).map(|l| levels - 1 - l).collect();
        let c = config.features;
        Self {
            key: UNet3d::new(
                config.in_channels,
                &config.unet_channels,
                config.scene_res,
                c,
                &taps,
                false,
                config.align_key_cells,
                device,
            ),
            query: UNet3d::new(
                config.in_channels,
                &config.unet_channels,
                config.crop_res,
                c,
                &taps,
                config.use_mask,
                false,
                device,
            ),
            // Zero weights and bias: every gain starts at exactly 1, so the gripper state and time
            // begin by changing nothing and the gains grow from what the loss asks of them. With
            // burn's default (Kaiming-uniform: weights and bias within +-0.71 for two inputs) a
            // gain started anywhere between about -1.1 and 3.1: some channels switched off or
            // flipped in sign for one gripper state and not the other.
            proprio_gain: config.proprio.then(|| {
                LinearConfig::new(PROPRIO_INPUTS, levels * c).with_initializer(Initializer::Zeros).init(device)
            }),
            head1: LinearConfig::new(2 * c + if config.proprio { PROPRIO_INPUTS } else { 0 }, config.head_hidden)
                .init(device),
            head2: LinearConfig::new(config.head_hidden, config.head_hidden).init(device),
            head3: LinearConfig::new(config.head_hidden, 4).init(device),
        }
    }

    /// Key features per level [C, T, T, T] (scaled by the proprio gains), query features per
    /// level [C, k, k, k] (already multiplied by the mask), and the mask logits, of one sample.
    pub fn features(
        &self,
        geo: &Geometry,
        scene: Tensor<4>,
        crop: Tensor<4>,
        proprio: [f32; 2],
    ) -> (Vec<Tensor<4>>, Vec<Tensor<4>>, Option<Tensor<1>>) {
        let mut all = self.features_batch(geo, scene.unsqueeze::<5>(), crop.unsqueeze::<5>(), &[proprio]);
        let one = all.pop().expect("a batch of one");
        (one.keys, one.queries, one.mask_logits)
    }

    /// [`Self::features`] of a batch: `scenes` [B, in_channels, S, S, S], `crops`
    /// [B, in_channels, Q, Q, Q] and one proprio pair per sample. Both U-Nets run once on the
    /// whole batch (their instance norms are per sample, so each sample's features are those
    /// it gets alone); the result is split per sample for the correlations.
    pub fn features_batch(
        &self,
        geo: &Geometry,
        scenes: Tensor<5>,
        crops: Tensor<5>,
        proprio: &[[f32; 2]],
    ) -> Vec<SampleFeatures> {
        let cfg = &geo.config;
        let device = scenes.device();
        let b = scenes.dims()[0];
        assert_eq!(proprio.len(), b, "one proprio pair per sample");
        assert_eq!(crops.dims()[0], b, "one crop per scene");
        let (mut keys, _) = self.key.forward(scenes);
        if let Some(gain) = &self.proprio_gain {
            // 1 + a learned linear map: a per-channel scale, the same at every cell.
            let p = float_tensor(proprio.iter().flatten().copied().collect(), [b, PROPRIO_INPUTS], &device);
            let gains = gain.forward(p).reshape([b, cfg.levels, cfg.features]);
            for (l, k) in keys.iter_mut().enumerate() {
                let g =
                    gains.clone().slice([0..b, l..l + 1, 0..cfg.features]).reshape([b, cfg.features, 1, 1, 1]) + 1.0;
                let dims = k.dims();
                *k = k.clone() * g.expand(dims);
            }
        }
        let (mut queries, mask) = self.query.forward(crops);
        if let Some(m) = &mask {
            // Multiply each level's query features by the mask, pooled to that level's size.
            let mut pooled = sigmoid(m.clone());
            for l in (0..cfg.levels).rev() {
                let dims = queries[l].dims();
                queries[l] = queries[l].clone() * pooled.clone().expand(dims);
                if l > 0 {
                    pooled = pool_mask(pooled, &device);
                }
            }
        }
        let q = cfg.crop_res;
        (0..b)
            .map(|i| {
                let one = |t: &Tensor<5>| {
                    let [_, c, n1, n2, n3] = t.dims();
                    t.clone().slice([i..i + 1, 0..c, 0..n1, 0..n2, 0..n3]).reshape([c, n1, n2, n3])
                };
                SampleFeatures {
                    keys: keys.iter().map(one).collect(),
                    queries: queries.iter().map(one).collect(),
                    mask_logits: mask.as_ref().map(|m| one(m).reshape([q * q * q])),
                }
            })
            .collect()
    }

    /// Scores one sample. `scene` is [in_channels, S, S, S], `crop` [in_channels, Q, Q, Q],
    /// `proprio` the gripper state and time (read with the config's `proprio`).
    /// With `teacher` the finer levels are built around the label's parents (training);
    /// without, around the previous level's argmax (inference).
    pub fn forward(
        &self,
        geo: &Geometry,
        scene: Tensor<4>,
        crop: Tensor<4>,
        proprio: [f32; 2],
        teacher: Option<&Label>,
    ) -> Output {
        let teachers = teacher.map(std::slice::from_ref);
        let mut all = self.forward_batch(geo, scene.unsqueeze::<5>(), crop.unsqueeze::<5>(), &[proprio], teachers);
        all.pop().expect("a batch of one")
    }

    /// [`Self::forward`] of a batch (shapes as in [`Self::features_batch`]), with one label per
    /// sample or none: the U-Nets run once for the batch, the correlations and the head per
    /// sample.
    pub fn forward_batch(
        &self,
        geo: &Geometry,
        scenes: Tensor<5>,
        crops: Tensor<5>,
        proprio: &[[f32; 2]],
        teachers: Option<&[Label]>,
    ) -> Vec<Output> {
        if let Some(t) = teachers {
            assert_eq!(t.len(), proprio.len(), "one label per sample");
        }
        let features = self.features_batch(geo, scenes, crops, proprio);
        features.into_iter().enumerate().map(|(i, f)| self.score(geo, f, proprio[i], teachers.map(|t| &t[i]))).collect()
    }

    /// One sample's levels, coarse to fine, and its open / collide head.
    fn score(&self, geo: &Geometry, features: SampleFeatures, proprio: [f32; 2], teacher: Option<&Label>) -> Output {
        let cfg = &geo.config;
        let SampleFeatures { keys, queries, mask_logits } = features;
        let device = keys[0].device();
        let mut levels = Vec::with_capacity(cfg.levels);
        let mut parent: Option<Choice> = None;
        for l in 0..cfg.levels {
            let key = keys[l].clone();
            let query = queries[l].clone();
            let t = cfg.translation_res(l);
            let scores = match parent {
                None => {
                    let kernels = rotate_kernels(query, &geo.level0_table, &device);
                    let logits = correlate_dense(key, kernels);
                    let j = geo.grids[0].len();
                    let mut candidates = Vec::with_capacity(j * t * t * t);
                    for r in 0..j {
                        for x in 0..t {
                            for y in 0..t {
                                for z in 0..t {
                                    candidates.push(Choice { cell: [x, y, z], rotation: r });
                                }
                            }
                        }
                    }
                    LevelScores {
                        log_probs: log_softmax(logits, 0),
                        candidates,
                        layout: Layout::Dense { res: t, rotations: j },
                    }
                }
                Some(p) => {
                    let rotations: Vec<u32> = geo.children[l - 1][p.rotation].clone();
                    let table = geo.candidate_table(l, p.rotation);
                    let kernels = rotate_kernels(query, &table, &device);
                    let start = p.cell.map(|c| 2 * c as i64 - 2);
                    let logits = correlate_window(key, kernels, start);
                    let mut candidates = Vec::with_capacity(rotations.len() * WINDOW.pow(3));
                    let mut outside = Vec::with_capacity(rotations.len() * WINDOW.pow(3));
                    for &r in &rotations {
                        for dx in 0..WINDOW {
                            for dy in 0..WINDOW {
                                for dz in 0..WINDOW {
                                    let cell = [start[0] + dx as i64, start[1] + dy as i64, start[2] + dz as i64];
                                    let inside = cell.iter().all(|&c| c >= 0 && (c as usize) < t);
                                    outside.push(if inside { 0.0f32 } else { -1e9 });
                                    candidates.push(Choice {
                                        cell: cell.map(|c| c.clamp(0, t as i64 - 1) as usize),
                                        rotation: r as usize,
                                    });
                                }
                            }
                        }
                    }
                    let n = outside.len();
                    let logits = logits + float_tensor(outside, [n], &device);
                    LevelScores {
                        log_probs: log_softmax(logits, 0),
                        candidates,
                        layout: Layout::Window { start, rotations },
                    }
                }
            };
            parent = Some(match teacher {
                Some(label) => label.levels[l],
                None => scores.argmax(),
            });
            levels.push(scores);
        }
        // Head: the global max of the finest key features and the feature at the chosen cell.
        let finest = keys[cfg.levels - 1].clone();
        let [c, t, _, _] = finest.dims();
        let chosen = parent.expect("at least one level").cell;
        let global = finest.clone().reshape([c, t * t * t]).max_dim(1).reshape([1, c]);
        let local = finest
            .slice([0..c, chosen[0]..chosen[0] + 1, chosen[1]..chosen[1] + 1, chosen[2]..chosen[2] + 1])
            .reshape([1, c]);
        let mut head_in = vec![global, local];
        if self.proprio_gain.is_some() {
            head_in.push(float_tensor(proprio.to_vec(), [1, PROPRIO_INPUTS], &device));
        }
        let h = relu(self.head1.forward(Tensor::cat(head_in, 1)));
        let h = relu(self.head2.forward(h));
        let out = self.head3.forward(h).reshape([4]);
        let open = log_softmax(out.clone().slice([0..2]), 0);
        let collide = log_softmax(out.slice([2..4]), 0);
        Output { levels, open, collide, mask_logits }
    }
}
