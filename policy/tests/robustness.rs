//! Bad configs and checkpoints refused before anything is allocated or trained on, a
//! diverged run that keeps its last good checkpoint, and resumed training that reproduces an
//! uninterrupted run bit for bit.

// The scratch folders of the workspace's own tests.
#[path = "../../tests/common/mod.rs"]
mod common;
use common::Scratch;

use burn::config::Config;
use policy::fit::{batch_for_step, fit};
use policy::{synthetic_sample, KeyframeTransporterConfig, TrainSample, TrainingConfig, Transporter};
use std::path::Path;

fn tiny_model() -> KeyframeTransporterConfig {
    KeyframeTransporterConfig::new(2, 16, 5, 0, 8, vec![8, 16]).with_head_hidden(32)
}

fn tiny() -> TrainingConfig {
    TrainingConfig::new(tiny_model()).with_learning_rate(3e-3)
}

fn scratch(name: &str) -> Scratch {
    Scratch::new(&format!("kt-policy-robust-{name}"))
}

fn json_of(c: &TrainingConfig) -> serde_json::Value {
    serde_json::to_value(c).unwrap()
}

/// The flat form of a config, every key at the top, as files from before the split are.
fn flat(c: &TrainingConfig) -> serde_json::Value {
    let mut v = json_of(c);
    let model = v.as_object_mut().unwrap().remove("model").unwrap();
    v.as_object_mut().unwrap().extend(model.as_object().unwrap().clone());
    v
}

fn load_json(dir: &Path, name: &str, text: &str) -> Result<TrainingConfig, String> {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    TrainingConfig::from_json_file(&p)
}

#[test]
fn bad_config_values_name_their_key_in_the_nested_and_the_flat_form() {
    let dir = scratch("configs");
    let preset = TrainingConfig::cpu_small();
    let nested = json_of(&preset);
    assert!(nested["model"]["levels"] == 2 && nested.get("levels").is_none(), "{nested}");
    let old = flat(&preset);
    assert_eq!(load_json(&dir, "ok.json", &nested.to_string()).unwrap(), preset);
    assert_eq!(load_json(&dir, "flat.json", &old.to_string()).unwrap(), preset);
    // The value errors name the key alone; a value of the wrong type is named by its place in
    // the file (TYPE marks those, where the nested form says "model.KEY").
    let cases: [(&str, serde_json::Value, &str); 28] = [
        ("batch_size", 0.into(), "batch_size is 0"),
        ("head_hidden", 0.into(), "head_hidden is 0"),
        ("unet_channels", serde_json::json!([]), "unet_channels (stages) is 0"),
        ("unet_channels", serde_json::json!([0, 16]), "unet_channels[0] is 0"),
        ("unet_channels", serde_json::json!([16, 0]), "unet_channels[1] is 0"),
        ("scene_res", 0.into(), "scene_res is 0"),
        ("scene_res", 100000.into(), "scene_res is 100000"),
        ("scene_res", 23.into(), "scene_res 23 must be a multiple"),
        ("crop_res", 99999.into(), "crop_res is 99999"),
        ("crop_res", 0.into(), "crop_res is 0"),
        ("crop_res", 8.into(), "crop_res 8 must be odd"),
        ("rotation_recursion", 10.into(), "TYPE is 10; it must be at most 4"),
        ("rotation_recursion", 4.into(), "recursion 5 at the finest level"),
        ("learning_rate", 1e30.into(), "learning_rate is 1000000000000000000000000000000"),
        ("learning_rate", 0.into(), "learning_rate is 0"),
        ("learning_rate", (-1).into(), "learning_rate is -1"),
        ("levels", 0.into(), "levels is 0"),
        ("levels", 10.into(), "levels is 10"),
        ("features", 0.into(), "features is 0"),
        ("workspace", 0.into(), "workspace is 0"),
        ("mask_weight", (-1).into(), "mask_weight is -1"),
        ("in_channels", 3.into(), "in_channels is 3"),
        ("in_channels", 5.into(), "in_channels is 5; it must be 7"),
        ("proprio", 1.into(), "TYPE is 1"),
        ("scene_res", "big".into(), "TYPE is \"big\""),
        ("use_mask", 1.into(), "TYPE is 1"),
        ("warmup_steps", (-3).into(), "TYPE is -3"),
        ("cosine_decay", "yes".into(), "TYPE is \"yes\""),
    ];
    for (key, value, expected) in cases {
        // A model key is one the nested form writes inside "model".
        let in_model = nested["model"].get(key).is_some();
        let mut n = nested.clone();
        if in_model {
            n["model"][key] = value.clone();
        } else {
            n[key] = value.clone();
        }
        let path = if in_model { format!("model.{key}") } else { key.to_string() };
        let want = expected.replace("TYPE", &format!("key \"{path}\""));
        let e = load_json(&dir, "bad.json", &n.to_string()).unwrap_err();
        assert!(e.contains("bad.json") && e.contains(&want), "nested {key} = {value}: expected \"{want}\" in: {e}");
        let mut f = old.clone();
        f[key] = value.clone();
        let want = expected.replace("TYPE", &format!("key \"{key}\""));
        let e = load_json(&dir, "bad_flat.json", &f.to_string()).unwrap_err();
        assert!(e.contains("bad_flat.json") && e.contains(&want), "flat {key} = {value}: expected \"{want}\" in: {e}");
    }
    let mut unknown = nested.clone();
    unknown["scene_resolution"] = 24.into();
    let e = load_json(&dir, "unknown.json", &unknown.to_string()).unwrap_err();
    assert!(e.contains("unknown key \"scene_resolution\"") && e.contains("known keys: model, "), "{e}");
    let mut unknown = nested.clone();
    unknown["model"]["scene_resolution"] = 24.into();
    let e = load_json(&dir, "unknown.json", &unknown.to_string()).unwrap_err();
    assert!(e.contains("unknown key \"model.scene_resolution\"") && e.contains("model.scene_res"), "{e}");
    let mut unknown = old.clone();
    unknown["scene_resolution"] = 24.into();
    let e = load_json(&dir, "unknown.json", &unknown.to_string()).unwrap_err();
    assert!(e.contains("unknown key \"scene_resolution\"") && e.contains("scene_res, "), "{e}");
    // A model key beside "model" would be ambiguous: refused, not silently preferred.
    let mut both = nested.clone();
    both["levels"] = 2.into();
    let e = load_json(&dir, "both.json", &both.to_string()).unwrap_err();
    assert!(e.contains("key \"levels\" is a model key") && e.contains("inside"), "{e}");
    let mut not_object = nested.clone();
    not_object["model"] = serde_json::json!([2, 24]);
    let e = load_json(&dir, "model.json", &not_object.to_string()).unwrap_err();
    assert!(e.contains("key \"model\" is [2,24]; it must be an object"), "{e}");
    // A key given twice, at the top of either form and inside "model".
    let twice = old.to_string().replacen("\"levels\":2", "\"levels\":2,\"levels\":1", 1);
    assert!(twice.contains("\"levels\":1"), "{twice}");
    let e = load_json(&dir, "twice.json", &twice).unwrap_err();
    assert!(e.contains("key \"levels\" is given twice"), "{e}");
    let twice = nested.to_string().replacen("\"levels\":2", "\"levels\":2,\"levels\":1", 1);
    let e = load_json(&dir, "twice.json", &twice).unwrap_err();
    assert!(e.contains("key \"model.levels\" is given twice"), "{e}");
    let twice = nested.to_string().replacen("\"batch_size\":4", "\"batch_size\":4,\"batch_size\":8", 1);
    assert!(twice.contains("\"batch_size\":8"), "{twice}");
    let e = load_json(&dir, "twice.json", &twice).unwrap_err();
    assert!(e.contains("key \"batch_size\" is given twice"), "{e}");
    let mut missing = nested.clone();
    missing["model"].as_object_mut().unwrap().remove("scene_res");
    let e = load_json(&dir, "m.json", &missing.to_string()).unwrap_err();
    assert!(e.contains("missing key \"model.scene_res\""), "{e}");
    let mut missing = old.clone();
    missing.as_object_mut().unwrap().remove("scene_res");
    assert!(load_json(&dir, "m.json", &missing.to_string()).unwrap_err().contains("missing key \"scene_res\""));
    // Only the training keys: the model is missing altogether.
    let mut no_model = nested.clone();
    no_model.as_object_mut().unwrap().remove("model");
    let e = load_json(&dir, "nm.json", &no_model.to_string()).unwrap_err();
    assert!(e.contains("missing key \"levels\""), "{e}");
    let nan = nested.to_string().replace("\"learning_rate\":0.001", "\"learning_rate\":NaN");
    assert!(nan.contains("NaN"));
    assert!(load_json(&dir, "nan.json", &nan).unwrap_err().contains("not valid JSON"));
    assert!(load_json(&dir, "empty.json", "").unwrap_err().contains("not valid JSON"));
    assert!(load_json(&dir, "list.json", "[1, 2]").unwrap_err().contains("JSON object"));
    // The presets themselves are valid, at the edge of nothing.
    for name in TrainingConfig::PRESETS {
        TrainingConfig::preset(name).unwrap().validate().unwrap();
    }
    tiny().validate().unwrap();
    // Transporter::new refuses an invalid config instead of allocating for it.
    let huge = TrainingConfig { model: KeyframeTransporterConfig { scene_res: 100000, ..tiny_model() }, ..tiny() };
    assert!(Transporter::new(huge, 0).is_err());
}

#[test]
fn the_readme_config_file_reads_as_cpu_medium_its_left_out_keys_at_their_defaults() {
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../README.md")).unwrap();
    let from = readme.find("A config file").expect("the README's config section");
    let block = readme[from..].split("```json").nth(1).and_then(|b| b.split("```").next()).expect("a json block");
    let dir = scratch("readme");
    let config = load_json(&dir, "readme.json", block).unwrap();
    assert_eq!(config, TrainingConfig::cpu_medium());
    // Only the keys without a default, in either form.
    let required = r#"{"levels": 2, "scene_res": 16, "crop_res": 5, "rotation_recursion": 0, "features": 8, "unet_channels": [8, 16]}"#;
    let defaults = TrainingConfig::new(KeyframeTransporterConfig::new(2, 16, 5, 0, 8, vec![8, 16]));
    assert_eq!(load_json(&dir, "flat.json", required).unwrap(), defaults);
    assert_eq!(load_json(&dir, "nested.json", &format!("{{\"model\": {required}}}")).unwrap(), defaults);
}

#[test]
fn a_flat_config_from_before_the_split_reads_as_its_preset() {
    // The checkpoint config of a committed result, written in the flat form.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../results/cpu_medium_open_drawer/cpu-medium/config.json");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("\"levels\": 3") && !text.contains("\"model\""), "not the flat form: {text}");
    assert_eq!(TrainingConfig::from_json_file(&path).unwrap(), TrainingConfig::cpu_medium());
}

#[test]
fn a_corrupted_checkpoint_is_refused_by_its_checksum() {
    let dir = scratch("ckpt");
    let mut t = Transporter::new(tiny(), 3).unwrap();
    let samples: Vec<_> = (0..2).map(|i| synthetic_sample(&t, 300 + i)).collect();
    t.train_step(&samples);
    t.save(&dir).unwrap();
    Transporter::load(&dir, Some(&tiny_model())).unwrap();
    for file in ["model.bpk", "optimizer.bpk", "state.json", "config.json"] {
        let p = dir.join(file);
        let good = std::fs::read(&p).unwrap();
        let mut flipped = good.clone();
        let at = flipped.len() * 2 / 3;
        flipped[at] ^= 0x10;
        std::fs::write(&p, &flipped).unwrap();
        let e = Transporter::load(&dir, None).err().expect("a flipped byte is refused").to_string();
        assert!(e.contains(file) && e.contains("checksum"), "{file}: {e}");
        std::fs::write(&p, &good).unwrap();
    }
    std::fs::remove_file(dir.join("checksums.json")).unwrap();
    let e = Transporter::load(&dir, None).err().unwrap().to_string();
    assert!(e.contains("checksums.json"), "{e}");
}

#[test]
fn a_diverged_run_stops_and_keeps_its_last_checkpoint() {
    let dir = scratch("diverge");
    let config = tiny().with_learning_rate(1.0).with_batch_size(2);
    let mut t = Transporter::new(config, 1).unwrap();
    let samples: Vec<_> = (0..4).map(|i| synthetic_sample(&t, 400 + i)).collect();
    fit(&mut t, &samples, 1, 1, &dir, |_| {}).unwrap();
    let saved = std::fs::read(dir.join("model.bpk")).unwrap();
    // Adam at a learning rate of 1 leaves the weights huge; make them non-finite outright so
    // the test does not depend on how many steps that takes.
    let mut t = Transporter::load(&dir, None).unwrap();
    t.config.learning_rate = 1.0;
    let poisoned = poison(&t);
    t.model = poisoned;
    let e = fit(&mut t, &samples, 3, 1, &dir, |_| {}).unwrap_err();
    assert!(e.contains("step 2") && (e.contains("NaN") || e.contains("inf")), "{e}");
    assert_eq!(std::fs::read(dir.join("model.bpk")).unwrap(), saved, "the last good checkpoint was replaced");
    let e = t.save(&dir).unwrap_err().to_string();
    assert!(e.contains("not finite"), "{e}");
}

/// The model with one weight set to NaN.
fn poison(t: &Transporter) -> policy::KeyframeTransporter {
    use burn::module::{Module, ModuleMapper, Param};
    use burn::tensor::Tensor;
    struct Nan(bool);
    impl ModuleMapper for Nan {
        fn map_float<const D: usize>(&mut self, p: Param<Tensor<D>>) -> Param<Tensor<D>> {
            if self.0 {
                return p;
            }
            self.0 = true;
            p.map(|t| t.clone().mul_scalar(f32::NAN))
        }
    }
    t.model.clone().map(&mut Nan(false))
}

/// Parameters as raw bits, for bit-for-bit comparison.
fn weights(t: &Transporter) -> Vec<u32> {
    use burn::module::{Module, ModuleVisitor, Param};
    use burn::tensor::Tensor;
    #[derive(Default)]
    struct Bits(Vec<u32>);
    impl ModuleVisitor for Bits {
        fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
            let v: Vec<f32> = p.val().into_data().convert::<f32>().try_into_vec::<f32>().unwrap();
            self.0.extend(v.iter().map(|x| x.to_bits()));
        }
    }
    let mut b = Bits::default();
    t.model.visit(&mut b);
    b.0
}

#[test]
fn a_run_with_a_schedule_resumed_after_a_crash_reproduces_an_uninterrupted_run() {
    // Warm-up over 2 of 4 steps, then the cosine decay: a run that stopped after its step-2
    // checkpoint and was resumed with the same --steps takes the same steps at the same rates.
    let config = tiny().with_batch_size(2).with_warmup_steps(2).with_cosine_decay(true);
    let make = || Transporter::new(config.clone(), 11).unwrap();
    let samples: Vec<_> = (0..6).map(|i| synthetic_sample(&make(), 500 + i)).collect();
    let straight_dir = scratch("straight-schedule");
    let mut straight = make();
    let mut straight_losses = Vec::new();
    fit(&mut straight, &samples, 4, 0, &straight_dir, |s| straight_losses.push(s.loss)).unwrap();
    let csv = std::fs::read_to_string(straight_dir.join("curves.csv")).unwrap();
    let rates: Vec<f64> = csv.lines().skip(1).map(|l| l.split(',').nth(1).unwrap().parse().unwrap()).collect();
    let peak = config.learning_rate;
    // Warm-up: a half, then the peak; decay over the last 2: the peak, then half of it.
    let expected = [peak / 2.0, peak, peak, peak / 2.0];
    assert_eq!(rates.len(), 4);
    for (r, e) in rates.iter().zip(expected) {
        assert!((r - e).abs() < 1e-12 * peak, "{rates:?}");
    }

    // The crash: the folder as it stood after step 2's checkpoint, copied out during step 3.
    let run_dir = scratch("crashing-schedule");
    let crashed = scratch("crashed-schedule");
    let mut first = make();
    let mut losses = Vec::new();
    fit(&mut first, &samples, 4, 2, &run_dir, |s| {
        if s.step == 3 {
            for e in std::fs::read_dir(&run_dir).unwrap() {
                let e = e.unwrap();
                if e.path().is_file() {
                    std::fs::copy(e.path(), crashed.join(e.file_name())).unwrap();
                }
            }
        }
        if s.step <= 2 {
            losses.push(s.loss);
        }
    })
    .unwrap();
    let mut resumed = Transporter::load(&crashed, Some(&config.model)).unwrap();
    assert_eq!(resumed.step, 2);
    fit(&mut resumed, &samples, 4, 0, &crashed, |s| losses.push(s.loss)).unwrap();
    assert_eq!(losses, straight_losses);
    assert_eq!(weights(&resumed), weights(&straight));
}

#[test]
fn keyframe_share_draws_the_keyframes_own_samples_as_often_as_asked() {
    let make = |share: f64| Transporter::new(tiny().with_augment(false).with_keyframe_share(share), 11).unwrap();
    // Two keyframe samples among six: the others stand for dense frames.
    let samples: Vec<_> =
        (0..6).map(|i| TrainSample { keyframe: i < 2, ..synthetic_sample(&make(0.0), 700 + i) }).collect();
    let drawn = |share: f64| -> (usize, usize) {
        let t = make(share);
        let all: Vec<TrainSample> = (0..300).flat_map(|step| batch_for_step(&t, &samples, step)).collect();
        (all.iter().filter(|s| s.keyframe).count(), all.len())
    };
    let (k, n) = drawn(1.0);
    assert_eq!((k, n), (n, 1200), "a share of 1 draws keyframes only");
    // Alike: about 2 in 6; half from the keyframes: about 1/2 + 1/2 x 2/6 = 2/3.
    let (k, n) = drawn(0.0);
    let alike = k as f64 / n as f64;
    assert!((0.28..0.39).contains(&alike), "{alike}");
    let (k, n) = drawn(0.5);
    let half = k as f64 / n as f64;
    assert!((0.61..0.72).contains(&half), "{half}");
    // No keyframe samples at all: the share has nothing to draw from, and all samples are drawn.
    let dense: Vec<_> = samples.iter().map(|s| TrainSample { keyframe: false, ..s.clone() }).collect();
    assert_eq!(batch_for_step(&make(0.5), &dense, 3).len(), 4);
}

#[test]
fn resumed_training_reproduces_an_uninterrupted_run() {
    let config = tiny().with_batch_size(2);
    let make = || Transporter::new(config.clone(), 11).unwrap();
    let samples: Vec<_> = (0..6).map(|i| synthetic_sample(&make(), 500 + i)).collect();
    // Each step's batch depends on the seed and the step only.
    let t = make();
    assert_eq!(batch_for_step(&t, &samples, 2), batch_for_step(&t, &samples, 2));
    assert_ne!(batch_for_step(&t, &samples, 2), batch_for_step(&t, &samples, 3));

    let straight_dir = scratch("straight");
    let mut straight = make();
    let mut straight_losses = Vec::new();
    fit(&mut straight, &samples, 4, 0, &straight_dir, |s| straight_losses.push(s.loss)).unwrap();

    let split_dir = scratch("split");
    let mut first = make();
    let mut losses = Vec::new();
    fit(&mut first, &samples, 2, 0, &split_dir, |s| losses.push(s.loss)).unwrap();
    drop(first);
    let mut resumed = Transporter::load(&split_dir, Some(&config.model)).unwrap();
    assert_eq!((resumed.step, resumed.seed), (2, 11));
    // `total_steps` is the total: 2 more steps, not 4.
    fit(&mut resumed, &samples, 4, 0, &split_dir, |s| losses.push(s.loss)).unwrap();
    assert_eq!(resumed.step, 4);
    assert_eq!(losses, straight_losses);
    assert_eq!(weights(&resumed), weights(&straight));
    // A run already at its total does nothing.
    assert!(fit(&mut resumed, &samples, 4, 0, &split_dir, |_| {}).unwrap().is_none());
    let _ = TrainingConfig::load(split_dir.join("config.json")).unwrap();
}

/// Replaces a checkpoint's config.json with `text`, its checksum updated so that only the
/// config's content differs.
fn rewrite_config(dir: &Path, text: &str) {
    use sha2::{Digest, Sha256};
    std::fs::write(dir.join("config.json"), text).unwrap();
    let sums_path = dir.join("checksums.json");
    let mut sums: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&sums_path).unwrap()).unwrap();
    let hex: String = Sha256::digest(text.as_bytes()).iter().map(|b| format!("{b:02x}")).collect();
    sums["config.json"] = serde_json::Value::String(hex);
    std::fs::write(&sums_path, serde_json::to_string(&sums).unwrap()).unwrap();
}

#[test]
fn a_checkpoint_written_before_the_config_split_loads_with_its_weights() {
    let dir = scratch("flat-ckpt");
    let mut t = Transporter::new(tiny().with_batch_size(2), 4).unwrap();
    let samples: Vec<_> = (0..2).map(|i| synthetic_sample(&t, 600 + i)).collect();
    t.train_step(&samples);
    t.save(&dir).unwrap();
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("config.json")).unwrap()).unwrap();
    assert!(written["model"].is_object(), "kt train writes the nested form: {written}");
    rewrite_config(&dir, &serde_json::to_string_pretty(&flat(&t.config)).unwrap());
    let old = Transporter::load(&dir, Some(&tiny_model())).unwrap();
    assert_eq!(old.config, t.config);
    assert_eq!(weights(&old), weights(&t));
    let lean = policy::InferenceModel::load(&dir, None).unwrap();
    assert_eq!(lean.config, t.config);
}

#[test]
fn checkpoints_from_before_the_aligned_grid_or_the_current_inputs_are_refused() {
    // Each key was added with a change that gives old weights other meanings: the aligned
    // rotation grid; the inputs (RGB and occupancy, proprio, the cell-centred key grid).
    for key in ["align_top_down", "proprio"] {
        let dir = scratch(&format!("before-{key}"));
        let t = Transporter::new(tiny(), 5).unwrap();
        t.save(&dir).unwrap();
        Transporter::load(&dir, None).unwrap();
        // The config file as releases before the key wrote it (flat, before the split), its
        // checksum updated so that only the missing key is wrong.
        let mut config = flat(&t.config);
        config.as_object_mut().unwrap().remove(key).expect("the key is written");
        rewrite_config(&dir, &serde_json::to_string_pretty(&config).unwrap());
        let e = Transporter::load(&dir, None).err().expect("refused").to_string();
        assert!(e.contains(key) && e.contains("train it again"), "{e}");
    }
}
