//! The model's sizes (`KeyframeTransporterConfig`, what a checkpoint's weights depend on) nested
//! in the training run's config (`TrainingConfig`: loss weights, optimiser, batches), burn's
//! pattern, with three presets. A config file is the nested form (`{"model": {...}, ...}`) or,
//! as files written before the split are, one flat object of both sets of keys.

use burn::config::Config;

/// Every size and switch of the Keyframe Transporter itself: what `KeyframeTransporter::new`
/// and inference read. Level 0 is the coarsest.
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
    /// Voxel channels the networks read, the first ones of harness::voxel's grids: 7 is RGB,
    /// occupancy and the points' mean offset from the voxel centre (a vector, which the in-hand
    /// crop turns into the gripper frame and the augmentation turns with the grid); 4 leaves
    /// the offsets out.
    #[config(default = 7)]
    pub in_channels: usize,
    /// Condition on the gripper's open state (1 open, -1 closed) and the time (RLBench's
    /// baselines' 1 - i / 24 mapped to [-1, 1] for step i of a 25-step episode): they scale each
    /// key feature channel of each level by a learned gain, and enter the open / collide head.
    /// A per-channel gain keeps the key network translation-equivariant; constant input channels
    /// would not, since the zero padding makes the grid's borders visible in them.
    #[config(default = true)]
    pub proprio: bool,
    /// Downsample the key network with 4^3 kernels (stride 2, padding 1), so that each coarse
    /// cell's feature is centred on the middle of the fine cells it covers, the centre of the
    /// translation bin it scores. A 3^3 kernel centres coarse cell i on fine cell 2i, half a fine
    /// cell off. The query network keeps 3^3 kernels: its cells are centred on the tool centre.
    #[config(default = true)]
    pub align_key_cells: bool,
    /// Hidden width of the open / ignore-collision head.
    #[config(default = 256)]
    pub head_hidden: usize,
    /// Turn every level's rotation grid so that a finest-level rotation is exactly top-down
    /// (so3_grid::So3Grid::top_down_alignment). Checkpoints from before this key existed were
    /// trained unaligned and are refused.
    #[config(default = true)]
    pub align_top_down: bool,
    /// The in-hand mask (an ablation switch): off, the query network reads the whole crop, at
    /// inference too, and training computes no mask labels.
    #[config(default = true)]
    pub use_mask: bool,
}

/// One training run's config: the model it trains, and how.
#[derive(Config, Debug, PartialEq)]
pub struct TrainingConfig {
    pub model: KeyframeTransporterConfig,
    /// Weight of the in-hand mask loss, the squared error summed over the crop's labelled voxels
    /// (the paper's sum, not a mean).
    #[config(default = 1.0)]
    pub mask_weight: f64,
    /// The bi-equivariant augmentation of every batch (an ablation switch).
    #[config(default = true)]
    pub augment: bool,
    /// Learning rate of Adam (the peak, with a schedule).
    #[config(default = 1e-4)]
    pub learning_rate: f64,
    /// Steps over which the learning rate rises linearly to `learning_rate` (0: none).
    #[config(default = 0)]
    pub warmup_steps: usize,
    /// After the warm-up, decay the learning rate along a half cosine to 0 at the run's last
    /// step (`kt train --steps`); off, it stays at `learning_rate`.
    #[config(default = false)]
    pub cosine_decay: bool,
    #[config(default = 4)]
    pub batch_size: usize,
    /// The share of each batch's samples drawn from the keyframes' own samples only, the rest
    /// from all samples alike (0: all alike, as PerAct's replay buffer). With PerAct's demo
    /// augmentation a keyframe that moves nothing but the gripper (a release) has one sample
    /// per demo against the dense frames' many on the way to the keyframe before it; drawing
    /// keyframes more often weighs it back. A deviation from the paper where above 0.
    #[config(default = 0.0)]
    pub keyframe_share: f64,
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
        Self::new(2, 24, 9, 0, 16, vec![16, 32]).with_head_hidden(64)
    }

    /// Three levels to the paper's 2.1 cm cells and 15 degree rotations, sized for a 2-core
    /// CPU: 12^3 -> 24^3 -> 48^3 translations (8.3, 4.2, 2.1 cm cells), 72 -> 576 -> 4,608
    /// rotations (60, 30, 15 degrees), a 17^3 in-hand crop (35 cm), 16 features, U-Net stages
    /// of 8, 16 and 32 channels.
    pub fn cpu_medium() -> Self {
        Self::new(3, 48, 17, 0, 16, vec![8, 16, 32]).with_head_hidden(64)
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

    /// Checks every size before anything is allocated for it; the error names the key. The
    /// bounds keep a model inside what one machine can hold: the paper's is 96 cells, a 33 crop
    /// and 36,864 finest rotations, and each bound leaves room above it.
    pub fn validate(&self) -> Result<(), String> {
        within("levels", self.levels, 1, MAX_LEVELS)?;
        within("unet_channels (stages)", self.unet_channels.len(), 1, 6)?;
        for (i, &c) in self.unet_channels.iter().enumerate() {
            within(&format!("unet_channels[{i}]"), c, 1, 1024)?;
        }
        if self.levels > self.unet_channels.len() + 1 {
            return Err(format!("{} levels need at least {} U-Net stages", self.levels, self.levels - 1));
        }
        within("scene_res", self.scene_res, 1, MAX_SCENE_RES)?;
        let stride = 1usize << (self.unet_channels.len() - 1);
        if self.scene_res % stride != 0 {
            return Err(format!(
                "scene_res {} must be a multiple of the U-Net's total stride {stride}",
                self.scene_res
            ));
        }
        let coarse = 1usize << (self.levels - 1);
        if self.scene_res % coarse != 0 {
            return Err(format!(
                "scene_res {} must be a multiple of {coarse}, so each of the {} levels halves it exactly",
                self.scene_res, self.levels
            ));
        }
        within("crop_res", self.crop_res, 1, MAX_CROP_RES.min(self.scene_res.max(1)))?;
        if self.crop_res % 2 == 0 {
            return Err(format!("crop_res {} must be odd", self.crop_res));
        }
        let finest = self.rotation_recursion as usize + self.levels - 1;
        if finest > MAX_ROTATION_RECURSION {
            return Err(format!(
                "rotation_recursion {} with {} levels gives recursion {finest} at the finest level ({} rotations); at most {MAX_ROTATION_RECURSION} ({} rotations)",
                self.rotation_recursion,
                self.levels,
                72u64.saturating_mul(8u64.saturating_pow(finest as u32)),
                72 * 8usize.pow(MAX_ROTATION_RECURSION as u32)
            ));
        }
        within("features", self.features, 1, 1024)?;
        if !INPUT_CHANNELS.contains(&self.in_channels) {
            return Err(format!(
                "in_channels is {}; it must be 7 (RGB, occupancy, offsets) or 4 (RGB, occupancy)",
                self.in_channels
            ));
        }
        within("head_hidden", self.head_hidden, 1, 65536)?;
        finite("workspace", self.workspace, 0.0, 100.0, true)?;
        Ok(())
    }
}

impl TrainingConfig {
    /// [`KeyframeTransporterConfig::paper`], trained at Adam's 1e-4 in batches of 4.
    pub fn paper() -> Self {
        Self::new(KeyframeTransporterConfig::paper())
    }

    /// [`KeyframeTransporterConfig::cpu_small`] at learning rate 1e-3.
    pub fn cpu_small() -> Self {
        Self::new(KeyframeTransporterConfig::cpu_small()).with_learning_rate(1e-3)
    }

    /// [`KeyframeTransporterConfig::cpu_medium`] at learning rate 1e-3.
    pub fn cpu_medium() -> Self {
        Self::new(KeyframeTransporterConfig::cpu_medium()).with_learning_rate(1e-3)
    }

    /// Each preset's name with its constructor, smallest first: `PRESETS` and `preset` both
    /// read this one list.
    const BUILDERS: [(&'static str, fn() -> Self); 3] =
        [("cpu-small", Self::cpu_small), ("cpu-medium", Self::cpu_medium), ("paper", Self::paper)];

    /// The names [`Self::preset`] knows, smallest first.
    pub const PRESETS: [&'static str; 3] = {
        let mut names = [""; 3];
        let mut i = 0;
        while i < names.len() {
            names[i] = Self::BUILDERS[i].0;
            i += 1;
        }
        names
    };

    pub fn preset(name: &str) -> Option<Self> {
        Self::BUILDERS.iter().find(|(n, _)| *n == name).map(|(_, build)| build())
    }

    /// The learning rate of the step with index `step` (0 for the first) of a run of `total`
    /// steps: linear warm-up over `warmup_steps`, then constant or a half-cosine decay that
    /// would reach 0 one step past the last.
    pub fn learning_rate_at(&self, step: usize, total: usize) -> f64 {
        let warm = if step < self.warmup_steps { (step + 1) as f64 / self.warmup_steps as f64 } else { 1.0 };
        let decay = if self.cosine_decay && total > self.warmup_steps {
            let progress = step.saturating_sub(self.warmup_steps) as f64 / (total - self.warmup_steps) as f64;
            0.5 * (1.0 + (std::f64::consts::PI * progress.min(1.0)).cos())
        } else {
            1.0
        };
        self.learning_rate * warm * decay
    }

    /// The model's sizes ([`KeyframeTransporterConfig::validate`]), then the training keys.
    pub fn validate(&self) -> Result<(), String> {
        self.model.validate()?;
        within("batch_size", self.batch_size, 1, 4096)?;
        within("warmup_steps", self.warmup_steps, 0, 10_000_000)?;
        finite("mask_weight", self.mask_weight, 0.0, 1e6, false)?;
        finite("learning_rate", self.learning_rate, 0.0, 1.0, true)?;
        finite("keyframe_share", self.keyframe_share, 0.0, 1.0, false)?;
        Ok(())
    }

    /// Reads a config JSON file, nested (`{"model": {...}, "learning_rate": ...}`, as
    /// `kt train` writes it) or flat (every key at the top, as files from before the split);
    /// a key with a default may be left out. Unknown keys, a key given twice, a model key
    /// outside `"model"` in a nested file, a value of the wrong type, and values out of range
    /// are refused with the file and the key named.
    pub fn from_json_file(path: &std::path::Path) -> Result<Self, String> {
        let at = |what: String| format!("{}: {what}", path.display());
        let bytes = harness::files::read_limited(path, 1 << 20).map_err(|e| at(format!("cannot read: {e}")))?;
        let value: serde_json::Value =
            serde_json::from_slice(&bytes).map_err(|e| at(format!("not valid JSON: {e}")))?;
        // serde_json keeps the last of two equal keys; a file that sets one twice is refused.
        if let Ok(FirstRepeat(Some(k))) = serde_json::from_slice::<FirstRepeat>(&bytes) {
            return Err(at(format!("key \"{k}\" is given twice")));
        }
        Self::from_json(value).map_err(at)
    }

    /// [`Self::from_json_file`] of a parsed value, whose repeated keys are already checked.
    fn from_json(value: serde_json::Value) -> Result<Self, String> {
        let serde_json::Value::Object(mut top) = value else {
            return Err("expected a JSON object of config keys".into());
        };
        let mut model = match top.remove("model") {
            Some(serde_json::Value::Object(model)) => {
                if let Some(k) = top.keys().find(|k| MODEL_KEYS.iter().any(|(m, _)| m == k)) {
                    return Err(format!("key \"{k}\" is a model key: in a file with \"model\" it belongs inside it"));
                }
                if let Some(k) = top.keys().find(|k| !TRAINING_KEYS.iter().any(|(t, _)| t == k)) {
                    return Err(unknown_key(k, "", std::iter::once("model").chain(names(&TRAINING_KEYS))));
                }
                check_keys(&model, &MODEL_KEYS, "model.")?;
                model
            }
            Some(other) => return Err(format!("key \"model\" is {other}; it must be an object of the model's keys")),
            None => {
                // The flat form: the model's keys are taken out of the top level.
                let mut model = serde_json::Map::new();
                for (k, _) in MODEL_KEYS {
                    if let Some(v) = top.remove(k) {
                        model.insert(k.to_string(), v);
                    }
                }
                if let Some(k) = top.keys().find(|k| !TRAINING_KEYS.iter().any(|(t, _)| t == k)) {
                    return Err(unknown_key(k, "", names(&MODEL_KEYS).chain(names(&TRAINING_KEYS))));
                }
                check_keys(&model, &MODEL_KEYS, "")?;
                model
            }
        };
        check_keys(&top, &TRAINING_KEYS, "")?;
        // burn's Config reads every field from the file; a key left out takes its default.
        let defaults = serde_json::to_value(Self::new(KeyframeTransporterConfig::new(1, 1, 1, 0, 1, vec![1])))
            .expect("a config serializes");
        for (k, v) in defaults["model"].as_object().expect("the model's keys") {
            model.entry(k.clone()).or_insert_with(|| v.clone());
        }
        for (k, v) in defaults.as_object().expect("the training keys").iter().filter(|(k, _)| *k != "model") {
            top.entry(k.clone()).or_insert_with(|| v.clone());
        }
        top.insert("model".into(), serde_json::Value::Object(model));
        let config: Self = serde_json::from_value(serde_json::Value::Object(top)).map_err(|e| e.to_string())?;
        config.validate()?;
        Ok(config)
    }

    /// The training keys (not the model's) whose values differ between this config and
    /// `asked`, as `key value (asked: other)`: a resumed run goes on with its checkpoint's
    /// training config, so a different learning rate or schedule asked for on resume would
    /// otherwise be dropped without a word.
    pub fn training_differences(&self, asked: &TrainingConfig) -> Vec<String> {
        let mine = serde_json::to_value(self).expect("a config serializes");
        let theirs = serde_json::to_value(asked).expect("a config serializes");
        names(&TRAINING_KEYS)
            .filter(|k| mine[*k] != theirs[*k])
            .map(|k| format!("{k} {} (asked: {})", mine[k], theirs[k]))
            .collect()
    }

    /// This config with `KEY=VALUE` overrides applied in order, as `kt train --set` gives them:
    /// KEY is a training key (`learning_rate`), a model key (`use_mask`) or its nested path
    /// (`model.use_mask`); VALUE is JSON (`1e-3`, `false`, `[8,16,32]`). Each override changes
    /// one key and keeps every other at this config's value, so an ablation over a preset
    /// differs from it in exactly the keys it names. The result is checked as a config file
    /// is (types, ranges); a malformed override, an unknown key, or one key set twice is
    /// refused with the override named.
    pub fn with_overrides<S: AsRef<str>>(self, overrides: &[S]) -> Result<Self, String> {
        if overrides.is_empty() {
            return Ok(self);
        }
        let mut value = serde_json::to_value(&self).expect("a config serializes");
        let mut seen: Vec<String> = Vec::new();
        for o in overrides {
            let o = o.as_ref();
            let at = |what: String| format!("--set {o}: {what}");
            let Some((key, raw)) = o.split_once('=') else {
                return Err(at("expected KEY=VALUE".into()));
            };
            let key = key.trim();
            let (path, name) = match key.strip_prefix("model.") {
                Some(k) if MODEL_KEYS.iter().any(|(m, _)| *m == k) => ("model", k),
                None if MODEL_KEYS.iter().any(|(m, _)| *m == key) => ("model", key),
                None if TRAINING_KEYS.iter().any(|(t, _)| *t == key) => ("", key),
                _ => {
                    let known = names(&TRAINING_KEYS)
                        .map(str::to_string)
                        .chain(names(&MODEL_KEYS).map(|k| format!("model.{k}")));
                    return Err(at(format!(
                        "unknown key \"{key}\" (known keys: {})",
                        known.collect::<Vec<_>>().join(", ")
                    )));
                }
            };
            let full = if path.is_empty() { name.to_string() } else { format!("{path}.{name}") };
            if seen.contains(&full) {
                return Err(at(format!("key \"{full}\" is set twice")));
            }
            seen.push(full);
            let v: serde_json::Value = serde_json::from_str(raw.trim())
                .map_err(|e| at(format!("the value \"{raw}\" is not JSON (a number, true / false, or a list): {e}")))?;
            let object = if path.is_empty() { &mut value } else { &mut value[path] };
            object.as_object_mut().expect("a config serializes to objects").insert(name.to_string(), v);
        }
        Self::from_json(value).map_err(|e| {
            format!("--set {}: {e}", overrides.iter().map(AsRef::as_ref).collect::<Vec<_>>().join(" --set "))
        })
    }
}

fn within(key: &str, v: usize, lo: usize, hi: usize) -> Result<(), String> {
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(format!("{key} is {v}; it must be between {lo} and {hi}"))
    }
}

fn finite(key: &str, v: f64, lo: f64, hi: f64, open_low: bool) -> Result<(), String> {
    if v.is_finite() && (if open_low { v > lo } else { v >= lo }) && v <= hi {
        Ok(())
    } else {
        let bracket = if open_low { "(" } else { "[" };
        Err(format!("{key} is {v}; it must be a number in {bracket}{lo}, {hi}]"))
    }
}

/// An unknown key's error, listing the keys that may stand where it does.
fn unknown_key<'a>(key: &str, prefix: &str, known: impl Iterator<Item = &'a str>) -> String {
    let known: Vec<String> = known.map(|k| format!("{prefix}{k}")).collect();
    format!("unknown key \"{prefix}{key}\" (known keys: {})", known.join(", "))
}

fn names<'a>(keys: &'a [(&'a str, Kind)]) -> impl Iterator<Item = &'a str> {
    keys.iter().map(|(k, _)| *k)
}

/// Every key of `object` is one of `keys` with a value of its type, and the required ones
/// are there; an error names the key as `prefix` + key (its path in a nested file).
fn check_keys(
    object: &serde_json::Map<String, serde_json::Value>,
    keys: &[(&str, Kind)],
    prefix: &str,
) -> Result<(), String> {
    for (key, v) in object {
        let Some((_, kind)) = keys.iter().find(|(k, _)| k == key) else {
            return Err(unknown_key(key, prefix, names(keys)));
        };
        let ok = match kind {
            Kind::Count => v.as_u64().is_some(),
            Kind::Number => v.as_f64().is_some(),
            Kind::Flag => v.is_boolean(),
            Kind::Counts => v.as_array().is_some_and(|a| a.iter().all(|x| x.as_u64().is_some())),
        };
        if !ok {
            return Err(format!("key \"{prefix}{key}\" is {v}; it must be {}", kind.says()));
        }
        if key == "rotation_recursion" && v.as_u64().is_some_and(|r| r > MAX_ROTATION_RECURSION as u64) {
            return Err(format!("key \"{prefix}{key}\" is {v}; it must be at most {MAX_ROTATION_RECURSION}"));
        }
    }
    for key in REQUIRED.iter().filter(|k| keys.iter().any(|(m, _)| m == *k)) {
        if !object.contains_key(*key) {
            return Err(format!("missing key \"{prefix}{key}\""));
        }
    }
    Ok(())
}

/// The first key that some JSON object in a document (at any depth) gives twice, as its path
/// (`model.levels`).
struct FirstRepeat(Option<String>);

impl<'de> serde::Deserialize<'de> for FirstRepeat {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visit;
        impl<'de> serde::de::Visitor<'de> for Visit {
            type Value = FirstRepeat;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("any JSON value")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<FirstRepeat, A::Error> {
                let mut keys: Vec<String> = Vec::new();
                let mut first = None;
                while let Some(k) = map.next_key::<String>()? {
                    let FirstRepeat(inner) = map.next_value::<FirstRepeat>()?;
                    if first.is_none() {
                        first = if keys.contains(&k) { Some(k.clone()) } else { inner.map(|i| format!("{k}.{i}")) };
                    }
                    keys.push(k);
                }
                Ok(FirstRepeat(first))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<FirstRepeat, A::Error> {
                let mut first = None;
                while let Some(FirstRepeat(inner)) = seq.next_element::<FirstRepeat>()? {
                    first = first.or(inner);
                }
                Ok(FirstRepeat(first))
            }
            fn visit_bool<E>(self, _: bool) -> Result<FirstRepeat, E> {
                Ok(FirstRepeat(None))
            }
            fn visit_i64<E>(self, _: i64) -> Result<FirstRepeat, E> {
                Ok(FirstRepeat(None))
            }
            fn visit_u64<E>(self, _: u64) -> Result<FirstRepeat, E> {
                Ok(FirstRepeat(None))
            }
            fn visit_f64<E>(self, _: f64) -> Result<FirstRepeat, E> {
                Ok(FirstRepeat(None))
            }
            fn visit_str<E>(self, _: &str) -> Result<FirstRepeat, E> {
                Ok(FirstRepeat(None))
            }
            fn visit_unit<E>(self) -> Result<FirstRepeat, E> {
                Ok(FirstRepeat(None))
            }
        }
        d.deserialize_any(Visit)
    }
}

/// The voxel channels a config may read: RGB, occupancy and offsets, or RGB and occupancy.
pub const INPUT_CHANNELS: [usize; 2] = [harness::voxel::CHANNELS, 4];
/// Proprio inputs with `proprio`: gripper state and time.
pub const PROPRIO_INPUTS: usize = 2;

/// Most coarse-to-fine levels.
pub const MAX_LEVELS: usize = 4;
/// Largest scene grid side: twice the paper's 96 (a 192^3 grid of 7 channels is 200 MB).
pub const MAX_SCENE_RES: usize = 192;
/// Largest in-hand crop side: twice the paper's 33, made odd.
pub const MAX_CROP_RES: usize = 65;
/// Deepest HEALPix SO(3) recursion at the finest level: 4 is 294,912 rotations, eight times
/// the paper's 36,864.
pub const MAX_ROTATION_RECURSION: usize = 4;

enum Kind {
    Count,
    Number,
    Flag,
    Counts,
}

impl Kind {
    fn says(&self) -> &'static str {
        match self {
            Kind::Count => "a whole number >= 0",
            Kind::Number => "a number",
            Kind::Flag => "true or false",
            Kind::Counts => "a list of whole numbers",
        }
    }
}

/// Every key of the model's config, and the type of its value.
const MODEL_KEYS: [(&str, Kind); 13] = [
    ("levels", Kind::Count),
    ("scene_res", Kind::Count),
    ("workspace", Kind::Number),
    ("crop_res", Kind::Count),
    ("rotation_recursion", Kind::Count),
    ("features", Kind::Count),
    ("unet_channels", Kind::Counts),
    ("in_channels", Kind::Count),
    ("proprio", Kind::Flag),
    ("align_key_cells", Kind::Flag),
    ("head_hidden", Kind::Count),
    ("align_top_down", Kind::Flag),
    ("use_mask", Kind::Flag),
];

/// Every key of the training config besides `model`, and the type of its value.
const TRAINING_KEYS: [(&str, Kind); 7] = [
    ("mask_weight", Kind::Number),
    ("augment", Kind::Flag),
    ("learning_rate", Kind::Number),
    ("warmup_steps", Kind::Count),
    ("cosine_decay", Kind::Flag),
    ("batch_size", Kind::Count),
    ("keyframe_share", Kind::Number),
];

/// Keys without a default (all the model's).
const REQUIRED: [&str; 6] = ["levels", "scene_res", "crop_res", "rotation_recursion", "features", "unet_channels"];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_change_only_the_keys_they_name_and_keep_the_presets_others() {
        let base = TrainingConfig::cpu_medium();
        let c = base.clone().with_overrides(&["model.use_mask=false", "augment=false"]).unwrap();
        assert!(!c.model.use_mask && !c.augment);
        // The preset's learning rate, not the struct's default: the trap of a config file
        // that leaves a key out.
        assert_eq!(c.learning_rate, 1e-3);
        let mut restored = c.clone().with_augment(true);
        restored.model.use_mask = true;
        assert_eq!(restored, base, "a key besides the two named changed");
        // A model key without its path, a list, a number in exponent form.
        let d = base.clone().with_overrides(&["unet_channels=[4, 8]", "learning_rate=2.5e-4"]).unwrap();
        assert_eq!(d.model.unet_channels, vec![4, 8]);
        assert_eq!(d.learning_rate, 2.5e-4);
        assert_eq!(base.clone().with_overrides::<&str>(&[]).unwrap(), base);
    }

    #[test]
    fn training_differences_name_the_training_keys_and_ignore_the_models() {
        let base = TrainingConfig::cpu_small();
        assert!(base.training_differences(&base.clone()).is_empty());
        // Model keys are the checkpoint's own shape, checked when it loads: not listed here.
        let other_model = base.clone().with_overrides(&["use_mask=false"]).unwrap();
        assert!(base.training_differences(&other_model).is_empty());
        let asked = base.clone().with_overrides(&["learning_rate=5e-4", "cosine_decay=true"]).unwrap();
        assert_eq!(
            base.training_differences(&asked),
            ["learning_rate 0.001 (asked: 0.0005)", "cosine_decay false (asked: true)"]
        );
    }

    #[test]
    fn bad_overrides_are_refused_naming_the_override() {
        let base = TrainingConfig::cpu_small();
        let err = |o: &[&str]| base.clone().with_overrides(o).unwrap_err();
        let e = err(&["use_mask"]);
        assert!(e.contains("--set use_mask") && e.contains("KEY=VALUE"), "{e}");
        let e = err(&["model.learning_rate=1e-3"]);
        assert!(e.contains("unknown key \"model.learning_rate\"") && e.contains("model.use_mask"), "{e}");
        let e = err(&["lerning_rate=1e-3"]);
        assert!(e.contains("unknown key \"lerning_rate\""), "{e}");
        let e = err(&["use_mask=no"]);
        assert!(e.contains("not JSON"), "{e}");
        let e = err(&["use_mask=1"]);
        assert!(e.contains("model.use_mask") && e.contains("true or false"), "{e}");
        let e = err(&["learning_rate=-1"]);
        assert!(e.contains("learning_rate is -1"), "{e}");
        let e = err(&["learning_rate=NaN"]);
        assert!(e.contains("not JSON"), "{e}");
        let e = err(&["use_mask=false", "model.use_mask=true"]);
        assert!(e.contains("\"model.use_mask\" is set twice"), "{e}");
        let e = err(&["keyframe_share=1.5"]);
        assert!(e.contains("keyframe_share is 1.5") && e.contains("[0, 1]"), "{e}");
        let e = err(&["keyframe_share=-0.1"]);
        assert!(e.contains("keyframe_share is -0.1"), "{e}");
        let e = err(&["rotation_recursion=9"]);
        assert!(e.contains("rotation_recursion") && e.contains("at most"), "{e}");
    }

    #[test]
    fn the_learning_rate_warms_up_then_decays_along_a_half_cosine() {
        let c = TrainingConfig::cpu_small().with_learning_rate(1.0);
        // Off by default: the same rate at every step.
        assert!((0..10).all(|s| c.learning_rate_at(s, 10) == 1.0));
        let w = c.clone().with_warmup_steps(4);
        let rates: Vec<f64> = (0..6).map(|s| w.learning_rate_at(s, 10)).collect();
        assert_eq!(rates, [0.25, 0.5, 0.75, 1.0, 1.0, 1.0]);
        let d = w.with_cosine_decay(true);
        assert_eq!(d.learning_rate_at(3, 10), 1.0, "the warm-up's last step is at the peak");
        assert_eq!(d.learning_rate_at(4, 10), 1.0, "the decay starts at the peak");
        // Half-way through the 6 decay steps, half the peak; the last step above 0.
        assert!((d.learning_rate_at(7, 10) - 0.5).abs() < 1e-12);
        let last = d.learning_rate_at(9, 10);
        assert!(last > 0.0 && (last - 0.5 * (1.0 + (std::f64::consts::PI * 5.0 / 6.0).cos())).abs() < 1e-12);
        // A warm-up as long as the run leaves nothing to decay; steps past the end stay at 0.
        assert_eq!(d.learning_rate_at(3, 4), 1.0);
        assert!(d.learning_rate_at(20, 10).abs() < 1e-12);
    }
}
