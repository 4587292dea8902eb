//! `kt bench policy`: the coarse-to-fine search's size per level against dense scoring, and
//! inference and SGD-step times on the backend the build selects.

use crate::config::TrainingConfig;
use crate::fast_conv::{correlation_grad_timings, layer_timings, product_work, ProductWork};
use crate::train::{backend_name, synthetic_sample, Transporter};
use harness::bench::{peak_resident_bytes, repeat_times, BenchRow};

/// Scene grids up to this side are timed by default; larger configs are sized for a GPU.
const TIMED_BY_DEFAULT: usize = 48;

/// The benchmark's rows and the model's parameter count. `timings` times configs sized for a
/// GPU too; `progress` hears what is being timed.
pub fn policy_benchmarks(
    config: &TrainingConfig,
    timings: bool,
    repeats: usize,
    progress: &mut dyn FnMut(&str),
) -> Result<(Vec<BenchRow>, usize), String> {
    let mut t = Transporter::new(config.clone(), 0)?;
    let cfg = &config.model;
    let mut rows = Vec::new();
    let c = cfg.features as f64;
    let mut total_macs = 0.0;
    let mut total_candidates = 0.0;
    for l in 0..cfg.levels {
        let tr = cfg.translation_res(l) as f64;
        let k = cfg.kernel_res(l) as f64;
        let (cands, detail) = if l == 0 {
            let j = t.geometry.grids[0].len() as f64;
            (j * tr.powi(3), format!("{}^3 cells x {} rotations", tr, j))
        } else {
            let lists = &t.geometry.children[l - 1];
            let mean = lists.iter().map(|x| x.len()).sum::<usize>() as f64 / lists.len() as f64;
            (mean * (crate::model::WINDOW as f64).powi(3), format!("6^3 cells x {mean:.1} rotations, {}^3 grid", tr))
        };
        let macs = cands * c * k.powi(3);
        total_macs += macs;
        total_candidates += cands;
        rows.push(BenchRow {
            name: format!("level {l} correlation"),
            value: format!("{cands:.0} candidates, {macs:.2e} MAC"),
            detail: format!("{detail}, kernel {}^3 x {} features", k, cfg.features),
        });
    }
    let last = cfg.levels - 1;
    let dense = t.geometry.grids[last].len() as f64 * (cfg.translation_res(last) as f64).powi(3);
    let dense_macs = dense * c * (cfg.kernel_res(last) as f64).powi(3);
    rows.push(BenchRow {
        name: "coarse to fine, all levels".into(),
        value: format!("{total_candidates:.0} candidates, {total_macs:.2e} MAC"),
        detail: String::new(),
    });
    rows.push(BenchRow {
        name: "dense at the final resolution".into(),
        value: format!("{dense:.2e} candidates, {dense_macs:.2e} MAC"),
        detail: format!("{:.0}x the coarse-to-fine multiply-adds", dense_macs / total_macs),
    });
    if cfg.scene_res <= TIMED_BY_DEFAULT || timings {
        let backend = backend_name();
        let samples: Vec<_> = (0..config.batch_size as u64).map(|i| synthetic_sample(&t, i)).collect();
        progress(&format!("timing inference ({repeats} repeats after a warm-up) on {backend}"));
        t.predict(&samples[0].scene, &samples[0].crop, samples[0].proprio);
        let fwd = repeat_times(repeats, |i| {
            let s = &samples[i % samples.len()];
            t.predict(&s.scene, &s.crop, s.proprio);
        });
        let inputs: Vec<(&[f32], &[f32], [f32; 2])> =
            samples.iter().map(|s| (&s.scene[..], &s.crop[..], s.proprio)).collect();
        let together = repeat_times(repeats, |_| {
            t.predict_batch(&inputs);
        });
        progress(&format!("timing SGD steps ({repeats} repeats after a warm-up)"));
        t.train_step(&samples);
        let before = product_work();
        let step = repeat_times(repeats, |_| {
            t.train_step(&samples);
        });
        let products = product_work().since(before);
        rows.push(BenchRow {
            name: "inference (one observation)".into(),
            value: format!("{:.1} ms", fwd.median * 1e3),
            detail: format!("median of {repeats}; min {:.1} ms; {backend}", fwd.min * 1e3),
        });
        rows.push(BenchRow {
            name: format!("inference (batch of {})", inputs.len()),
            value: format!("{:.1} ms per observation", together.median * 1e3 / inputs.len() as f64),
            detail: format!("median of {repeats}: {:.1} ms per batch; {backend}", together.median * 1e3),
        });
        rows.push(BenchRow {
            name: format!("SGD step, batch {}", config.batch_size),
            value: format!("{:.1} ms", step.median * 1e3),
            detail: format!("median of {repeats}; min {:.1} ms; forward, backward, Adam; {backend}", step.min * 1e3),
        });
        if let Some(row) = product_row(products, repeats, step.mean) {
            rows.push(row);
        }
        if let Some((direct, im2col, macs)) = layer_timings(repeats) {
            rows.push(BenchRow {
                name: "U-Net layer: direct kernels".into(),
                value: format!("{:.2} ms, {:.1} GMAC/s", direct.median * 1e3, macs / direct.median * 1e-9),
                detail: format!(
                    "3^3, 16 to 16 channels, 4 x 24^3, forward, median of {repeats}; through im2col {:.2} ms \
                     ({:.1} GMAC/s), {:.2}x the direct time",
                    im2col.median * 1e3,
                    macs / im2col.median * 1e-9,
                    im2col.median / direct.median
                ),
            });
        }
        for (label, direct, im2col, macs) in correlation_grad_timings(repeats).unwrap_or_default() {
            rows.push(BenchRow {
                name: "correlation weight gradient".into(),
                value: format!("{:.2} ms, {:.1} GMAC/s", direct.median * 1e3, macs / direct.median * 1e-9),
                detail: format!(
                    "{label}, one sample, direct kernels, median of {repeats}; through im2col {:.2} ms ({:.1} GMAC/s), \
                     {:.2}x the direct time",
                    im2col.median * 1e3,
                    macs / im2col.median * 1e-9,
                    im2col.median / direct.median
                ),
            });
        }
        if let Some(peak) = peak_resident_bytes() {
            rows.push(BenchRow {
                name: "peak host memory".into(),
                value: format!("{:.2} GiB", peak as f64 / (1u64 << 30) as f64),
                detail: "resident set high-water mark of this process (GPU memory not included)".into(),
            });
        }
    } else {
        rows.push(BenchRow {
            name: "timings".into(),
            value: "skipped".into(),
            detail: "this config is sized for a GPU; --timings runs them anyway".into(),
        });
    }
    Ok((rows, burn::module::Module::num_params(&t.model)))
}

/// The SGD step's matrix products (`products`, summed over `repeats` steps whose mean took
/// `step_seconds`): their multiply-adds, their rate on one thread, and the share of the step's
/// thread time they fill. `None` where no product ran (a backend other than Flex).
fn product_row(products: ProductWork, repeats: usize, step_seconds: f64) -> Option<BenchRow> {
    if products.multiply_adds == 0 || products.thread_seconds <= 0.0 {
        return None;
    }
    let threads = rayon::current_num_threads();
    let macs = products.multiply_adds as f64 / repeats as f64;
    let seconds = products.thread_seconds / repeats as f64;
    Some(BenchRow {
        name: "SGD step: matrix products".into(),
        value: format!("{:.2e} MAC, {:.1} GMAC/s a thread", macs, macs / seconds * 1e-9),
        detail: format!(
            "{:.1} ms of thread time a step, {:.0} % of {threads} threads x the mean step; \
             at that rate on every thread and nothing else, a step would take {:.1} ms",
            seconds * 1e3,
            100.0 * seconds / (threads as f64 * step_seconds),
            seconds / threads as f64 * 1e3
        ),
    })
}
